"""Reads of the knowledge base run beside each other; a write has the store alone.

A read is held mid-evaluation by a custom SPARQL function (rdflib's engine calls it inside the
read) that waits on an event, so every "while A runs" below is a fact, not a race. All waits
are bounded by generous deadlines; nothing is measured.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest
from rdflib import RDFS, Literal, URIRef
from rdflib.plugins.sparql.operators import register_custom_function, \
    unregister_custom_function

from ontology import DATA, INSTANCES_GRAPH, KnowledgeBase, QueryTimeout, sparql

WAIT_S = 30.0  # bound of every wait; never a measure of speed
HOLD = URIRef("urn:cassia-test:hold")
P = f"PREFIX data: <{DATA}> PREFIX t: <urn:cassia-test:> PREFIX rdfs: <{RDFS}>\n"
HELD_QUERY = P + "SELECT ?s WHERE { ?s ?p ?o FILTER(t:hold(?s)) } LIMIT 1"
LIGHT = P + "SELECT ?o WHERE { data:probe data:says ?o }"
NAMED = P + "SELECT ?o WHERE { ?s data:says ?o }"  # sparql.select, with ?s bound
LABEL = P + "SELECT ?o WHERE { ?s rdfs:label ?o }"  # the same, by owlready2's SQL
PROBE = (URIRef(DATA + "probe"), URIRef(DATA + "says"), Literal("hello"))


class Hold:
    """The custom function: the first call signals ``entered``, runs ``inside`` (in the held
    thread, inside its read), then waits for ``release``."""

    def __init__(self) -> None:
        self.entered, self.release = threading.Event(), threading.Event()
        self.inside: Callable[[], None] | None = None
        self._first = True

    def __call__(self, *args) -> Literal:
        if self._first:
            self._first = False
            self.entered.set()
            if self.inside is not None:
                self.inside()
            assert self.release.wait(4 * WAIT_S), "the test never released the held read"
        return Literal(True)


@pytest.fixture
def hold():
    h = Hold()
    register_custom_function(HOLD, h, override=True)
    yield h
    h.release.set()
    unregister_custom_function(HOLD)


def _open(path) -> KnowledgeBase:
    kb = KnowledgeBase.open(path, seed=False)
    kb.add_triples([PROBE, (PROBE[0], RDFS.label, Literal("Hello"))])
    return kb


@pytest.fixture
def kb(tmp_path):
    kb = _open(tmp_path / "kb.sqlite3")
    yield kb
    kb.close()


class Call(threading.Thread):
    """``fn()`` in a thread, keeping its result or error."""

    def __init__(self, fn: Callable[[], object]) -> None:
        super().__init__(daemon=True)
        self.fn, self.result, self.error = fn, None, None
        self.done = threading.Event()

    def run(self) -> None:
        try:
            self.result = self.fn()
        except BaseException as exc:  # reported by the test thread
            self.error = exc
        finally:
            self.done.set()

    def outcome_of_run(self):
        """Start, then :meth:`outcome`."""
        self.start()
        return self.outcome()

    def outcome(self):
        assert self.done.wait(WAIT_S), "the call did not return"
        if self.error is not None:
            raise self.error
        return self.result


def _until(condition: Callable[[], bool]) -> None:
    """Wait (bounded) until ``condition()`` holds."""
    deadline = time.monotonic() + WAIT_S
    while not condition():
        assert time.monotonic() < deadline, "the condition never held"
        time.sleep(0.005)


def _held_read(kb: KnowledgeBase, hold: Hold) -> Call:
    a = Call(lambda: kb.query(HELD_QUERY))
    a.start()
    assert hold.entered.wait(WAIT_S), "the held read never started"
    return a


def _says(kb: KnowledgeBase) -> list[str]:
    return sorted(str(r[0]) for r in kb.query(LIGHT))


def test_reads_complete_while_another_read_is_held(kb, hold):
    """Before: one RLock for every read; a heavy query (up to its 10 s limit) or a Graph Store
    GET held every REST read (GET /state, /actors) for its whole run. Now B's query, its
    named query (owlready2's compiled SQL) and a count return while A is still inside its
    read."""
    a = _held_read(kb, hold)
    b = Call(lambda: (_says(kb), sparql.select(kb, NAMED, s=PROBE[0]),
                      sparql.select(kb, LABEL, s=PROBE[0]), kb.count(INSTANCES_GRAPH), kb.stale))
    b.start()
    says, named, label, count, _ = b.outcome()  # on the old code: blocks until A is released
    assert not a.done.is_set(), "A was still held while B ran"
    assert says == ["hello"] and named == [(Literal("hello"),)] and count == 2
    assert label == [(Literal("Hello"),)]
    hold.release.set()
    assert len(a.outcome()) == 1


def test_a_writer_waits_for_the_held_read_and_later_readers_wait_for_the_writer(kb, hold):
    """Writer preference: once a write waits, a new read queues behind it (a stream of
    reads cannot keep writes out), and sees the write once it gets in."""
    a = _held_read(kb, hold)
    w = Call(lambda: kb.add_triples([(PROBE[0], PROBE[1], Literal("written"))]))
    w.start()
    _until(lambda: kb._lock.waiting()[1] == 1)  # the writer waits for A
    r = Call(lambda: _says(kb))
    r.start()
    _until(lambda: kb._lock.waiting() == (1, 1))  # ... and the new reader for the writer
    assert not w.done.is_set() and not r.done.is_set()
    hold.release.set()
    a.outcome()
    w.outcome()
    assert r.outcome() == ["hello", "written"]  # it read after the write


def test_a_read_reentered_while_a_writer_waits_does_not_deadlock(kb, hold):
    """A thread inside its read reads again (a nested read) while a writer waits: it goes
    on (making it queue behind the writer, which waits for it, would deadlock both)."""
    w: list[Call] = []
    nested: dict[str, object] = {}

    def inside() -> None:  # in A's thread, inside A's read
        w.append(Call(lambda: kb.add_triples([(PROBE[0], PROBE[1], Literal("later"))])))
        w[0].start()
        _until(lambda: kb._lock.waiting()[1] == 1)
        nested["says"] = _says(kb)
        nested["named"] = sparql.select(kb, NAMED, s=PROBE[0])

    hold.inside = inside
    a = _held_read(kb, hold)
    _until(lambda: "named" in nested)
    assert nested == {"says": ["hello"], "named": [(Literal("hello"),)]}
    assert not w[0].done.is_set()
    hold.release.set()
    a.outcome()
    w[0].outcome()
    assert _says(kb) == ["hello", "later"]


def test_reads_never_see_half_a_transaction(kb):
    """Each transaction adds two triples; a read (two scans, or owlready2's SQL) sees both
    or neither, however it interleaves with the writes."""
    rounds = 40
    subject = [URIRef(f"{DATA}pair{i}") for i in range(rounds)]
    left, right = URIRef(DATA + "left"), URIRef(DATA + "right")
    # owlready2's SQL (one statement), and rdflib's engine (COUNT: a scan per pattern)
    q = P + "SELECT ?s ?l ?r WHERE { { ?s data:left ?l } UNION { ?s data:right ?r } }"
    q_count = P + ("SELECT ?s (COUNT(?x) AS ?n) WHERE { { ?s data:left ?x } UNION "
                   "{ ?s data:right ?x } } GROUP BY ?s")
    writing = threading.Event()

    def write() -> None:
        for s in subject:
            with kb.transaction():
                kb.add_triples([(s, left, Literal(1))])
                writing.set()
                kb.add_triples([(s, right, Literal(2))])

    def read() -> list[int]:
        counts = []
        for _ in range(rounds):
            seen: dict[str, int] = {}
            for row in kb.query(q):
                seen[str(row[0])] = seen.get(str(row[0]), 0) + 1
            counts.extend(seen.values())
            counts.extend(int(row[1]) for row in kb.query(q_count))
        return counts

    w = Call(write)
    readers = [Call(read) for _ in range(3)]
    w.start()
    assert writing.wait(WAIT_S)
    for r in readers:
        r.start()
    w.outcome()
    for r in readers:
        assert set(r.outcome()) <= {2}, "a read saw one triple of a pair"
    assert len(kb.query(q)) == 2 * rounds


def test_a_time_limit_stops_only_its_own_read(kb, hold):
    """Two timed reads at once: a heavy query (owlready2's SQL, stopped by the progress
    handler of its own connection) times out at its short limit; a light one with a generous
    limit, inside its read all the while, still answers."""
    kb.add_triples([(URIRef(f"{DATA}n{i}"), PROBE[1], Literal(i)) for i in range(200)])
    light = Call(lambda: kb.query(HELD_QUERY, timeout_s=4 * WAIT_S))
    light.start()
    assert hold.entered.wait(WAIT_S)
    heavy = P + "SELECT ?a WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }"
    with pytest.raises(QueryTimeout):
        kb.query(heavy, timeout_s=0.5)
    with pytest.raises(QueryTimeout):  # rdflib's engine (COUNT): its scans' deadline
        kb.query(P + "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }",
                 timeout_s=0.5)
    assert not light.done.is_set()
    hold.release.set()
    assert len(light.outcome()) == 1
    assert _says(kb) == ["hello"]  # the connections' handlers are gone: no timeout now


def test_the_writer_reads_its_own_uncommitted_writes(kb):
    others: list[Call] = []
    with kb.transaction():
        kb.add_triples([(PROBE[0], PROBE[1], Literal("mine"))])
        assert _says(kb) == ["hello", "mine"]
        assert sorted(sparql.select(kb, NAMED, s=PROBE[0])) == [(Literal("hello"),),
                                                                (Literal("mine"),)]
        others.append(Call(lambda: _says(kb)))
        others[0].start()
        _until(lambda: kb._lock.waiting()[0] == 1)  # another thread's read waits for the commit
    assert others[0].outcome() == ["hello", "mine"]
    with pytest.raises(ZeroDivisionError):
        with kb.transaction():
            kb.add_triples([(PROBE[0], PROBE[1], Literal("undone"))])
            assert "undone" in _says(kb)
            1 / 0
    assert _says(kb) == ["hello", "mine"]


def test_a_write_inside_a_read_fails_loudly(kb, hold):
    """Lock upgrade: the RLock let a read write; a shared read that writes would wait for
    itself (the write waits for all reads). It raises RuntimeError, and the store goes on."""
    with kb._read():
        with pytest.raises(RuntimeError, match="lock upgrade"):
            kb.add_triples([(PROBE[0], PROBE[1], Literal("no"))])
    got: list[BaseException] = []

    def inside() -> None:  # inside a query's evaluation
        try:
            kb.update(P + 'INSERT DATA { data:probe data:says "no" }')
        except BaseException as exc:
            got.append(exc)

    hold.inside = inside
    hold.release.set()
    assert len(kb.query(HELD_QUERY)) == 1
    assert len(got) == 1 and isinstance(got[0], RuntimeError) and "lock upgrade" in str(got[0])
    w = Call(lambda: kb.add_triples([(PROBE[0], PROBE[1], Literal("yes"))]))
    w.start()
    w.outcome()  # no lock was left behind
    assert _says(kb) == ["hello", "yes"]


def test_a_half_read_cursor_does_not_block_later_writes(kb):
    """A read's connection may keep a statement open (a scan abandoned half-way); its shared
    SQLite lock would make every later commit wait out the busy timeout and fail. The read's
    end closes its cursors."""
    with kb._read():
        scan = kb._store().triples((None, None, None))
        next(scan)  # one row of many: the statement stays open
        with kb._read():  # nested: the same connection
            assert _says(kb) == ["hello"]
    w = Call(lambda: kb.add_triples([(PROBE[0], PROBE[1], Literal("after"))]))
    w.start()
    w.outcome()
    assert _says(kb) == ["after", "hello"]
    del scan


def test_another_connection_sees_only_committed_writes(kb, tmp_path):
    """A second knowledge base on the same file (another process's view) reads through its
    own connections: committed writes only, and writing beside it works."""
    other = KnowledgeBase.open(tmp_path / "kb.sqlite3", seed=False)
    try:
        with kb.transaction():
            kb.add_triples([(PROBE[0], PROBE[1], Literal("pending"))])
            assert _says(other) == ["hello"]
        assert _says(other) == ["hello", "pending"]
        other.add_triples([(PROBE[0], PROBE[1], Literal("theirs"))])
        assert _says(kb) == ["hello", "pending", "theirs"]
    finally:
        other.close()


def test_an_in_memory_store_reads_in_turn(hold):
    """An in-memory SQLite database cannot be opened twice: reads share owlready2's one
    connection and so take turns (the old exclusive behaviour), with the same rules."""
    kb = _open(None)
    try:
        a = _held_read(kb, hold)
        b = Call(lambda: _says(kb))
        b.start()
        _until(lambda: kb._lock.waiting()[0] == 1)  # B waits for A
        assert not b.done.is_set()
        hold.release.set()
        a.outcome()
        assert b.outcome() == ["hello"]
        assert sparql.select(kb, NAMED, s=PROBE[0]) == [(Literal("hello"),)]
        with kb.transaction():
            kb.add_triples([(PROBE[0], PROBE[1], Literal("mine"))])
            assert _says(kb) == ["hello", "mine"]
        with kb._read():
            with pytest.raises(RuntimeError, match="lock upgrade"):
                kb.add_triples([(PROBE[0], PROBE[1], Literal("no"))])
    finally:
        kb.close()


def test_reads_after_close_fail_clearly(tmp_path):
    kb = _open(tmp_path / "kb.sqlite3")
    assert _says(kb) == ["hello"]
    kb.close()
    with pytest.raises(Exception, match="closed"):
        kb.query(LIGHT)


def test_owlready2s_sql_functions_work_on_a_reads_own_connection(kb):
    """owlready2 compiles REGEX to a Python SQL function it registered on its connection; a
    read's own connection has the same functions (else: "no such function: REGEX")."""
    q = P + 'SELECT ?o WHERE { ?s rdfs:label ?o FILTER(REGEX(?o, "^HEL", "i")) }'
    prepared = sparql.prepare_native(kb._world, q)
    assert prepared is not None and "regex" in prepared.sql.lower()

    def native() -> list:
        with kb._read():
            return sparql.native_rows(kb._store(), prepared, [])[1]

    with kb.transaction():  # the writer thread reads through owlready2's connection
        assert native() == [(Literal("Hello"),)]
    assert native() == [(Literal("Hello"),)]
    assert Call(native).outcome_of_run() == [(Literal("Hello"),)]
    assert sparql.select(kb, q) == [(Literal("Hello"),)]
