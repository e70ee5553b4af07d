"""``KnowledgeBase``: the persistent, transactional knowledge store (paper section 3).

An owlready2 ``World`` over one SQLite file (or memory). Named graphs are owlready2 ontologies
(see :mod:`ontology.vocab`). Every write runs in one SQLite transaction under a process lock and
an inter-process file lock: it lands whole or not at all and is committed before returning, so
``kill -9`` mid-write leaves the old state (SQLite's rollback journal) and a new process opening
the file sees every committed write. Reads share the process lock with each other, not with a
write (:mod:`ontology.rwlock`), so they never see a half-applied write of this process; each
reads through a connection of its own (:mod:`ontology.readers`) and sees committed data only,
which is all other processes ever see. An in-memory store has one connection: its reads take
turns.

Inference: the inferred graph is rebuilt from the asserted graphs by :meth:`reason`; the store
counts asserted revisions (:mod:`ontology.revision`) so it knows whether that graph is
:attr:`stale`. With :meth:`auto_reason` (the service) writes schedule the rebuild and reads that
see the inferred graph wait for it (:mod:`ontology.autoreason`).
"""
from __future__ import annotations

import fcntl
import os
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING

import owlready2
import rdflib
from rdflib.query import Result

from . import opening, revision
from . import sparql as _sparql
from .errors import KnowledgeError, QueryTimeout
from .inference import REASONERS, Inference
from .opening import BUSY_TIMEOUT_S, ONTOLOGY_FILE  # noqa: F401  (part of this module's API)
from .readers import ReaderPool
from .revision import Revisions
from .rwlock import ReadWriteLock
from .store import QuadStore, may_be_axiom
from .vocab import GRAPHS, INFERRED_GRAPH, INSTANCES_GRAPH, ONTOLOGY_GRAPH

if TYPE_CHECKING:
    from .autoreason import AutoReasoner



# The store's SQLite file inside a data directory (the service and `cassia kb` share it).
STORE_FILE = "kb.sqlite3"
# The graphs the reasoner reads: a write to one of them makes the inferred graph stale.
ASSERTED_GRAPHS = (ONTOLOGY_GRAPH, INSTANCES_GRAPH)


def _terminological(store: QuadStore, ctx: rdflib.URIRef, triples: Sequence[tuple],
                    remove: Sequence[tuple]) -> bool:
    """Whether added or removed triples may be class or property axioms. A removal pattern
    with a wildcard predicate or object counts when it matches such a triple."""
    if any(may_be_axiom(p, o) for _, p, o in triples):
        return True
    for s, p, o in remove:
        if p is not None and o is not None:
            if may_be_axiom(p, o):
                return True
        elif any(may_be_axiom(tp, to) for (_, tp, to), _ in store.triples((s, p, o), ctx)):
            return True
    return False


class KnowledgeBase(Inference):
    """The knowledge base. Use :meth:`open`; close with :meth:`close` (or ``with``)."""

    def __init__(self, world: owlready2.World, path: str | None, reasoner: str) -> None:
        self._world = world
        self._qs = world.graph
        self._db = world.graph.db
        self.path = path
        self.default_reasoner = reasoner
        self.reasoner_used: str | None = None  # last run, also read back from the store
        # Reads share the lock, each on a connection of its own; an in-memory database
        # cannot be opened twice, so there reads take turns on owlready2's connection.
        self._lock = ReadWriteLock(shared_reads=path is not None)
        self._readers = ReaderPool(path, BUSY_TIMEOUT_S, world) if path else None
        self._lock_file = open(path + ".lock", "a+") if path else None
        self._graph_cs: dict[str, int] = {}
        self._closed = False
        self._revisions_changed = False  # in the current write transaction
        self._asserted_written = False  # in the current write transaction
        self._terms_written = False  # in the current write transaction: maybe class axioms
        self._revisions = Revisions(0, 0, None)  # as last read or committed by this process
        self.auto_reasoner: AutoReasoner | None = None  # see auto_reason()

    # ---- lifecycle ----
    @classmethod
    def open(cls, path: str | os.PathLike | None = None, *, seed: bool = True,
             reasoner: str = "auto") -> "KnowledgeBase":
        """Open (creating if needed) the store at ``path``; ``None`` is an in-memory world.
        A new store gets the Cassia ontology; with ``seed`` also the evaluation kitchen
        (then it is reasoned over once)."""
        if reasoner not in REASONERS:
            raise KnowledgeError(f"unknown reasoner {reasoner!r}; use one of {REASONERS}",
                                 term=reasoner)
        world, filename = opening.connect(path)
        kb = cls(world, filename, reasoner)
        opening.initialize(kb, seed, reasoner)
        return kb

    def close(self) -> None:
        auto, self.auto_reasoner = self.auto_reasoner, None
        if auto is not None:  # first: its run needs the store open
            auto.stop()
        self._lock.acquire_write()
        try:
            if self._closed:
                return
            self._closed = True
            try:
                if self._readers is not None:
                    self._readers.close()
                self._db.commit()
                self._world.close()
            finally:
                if self._lock_file:
                    self._lock_file.close()
        finally:
            self._lock.release_write()

    def __enter__(self) -> "KnowledgeBase":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- graphs ----
    def _load_graph_ids(self) -> None:
        rows = self._qs.execute("SELECT c, iri FROM ontologies").fetchall()
        self._graph_cs = {iri.rstrip("#"): c for c, iri in rows if iri.rstrip("#") in GRAPHS}

    def graphs(self) -> list[str]:
        """IRIs of the named graphs: asserted ontology, instances, inferred, state, history."""
        return list(GRAPHS)

    def count(self, graph: str | None = None) -> int:
        """Number of triples in ``graph`` (all graphs when None)."""
        with self._read():
            return len(self._store(graphs=[graph] if graph else None))

    def _cs(self, graphs: Sequence[str]) -> list[int]:
        out = []
        for iri in graphs:
            c = self._graph_cs.get(str(iri).rstrip("#"))
            if c is None:
                raise KnowledgeError(f"unknown graph <{iri}>; known graphs: {', '.join(GRAPHS)}",
                                     term=str(iri))
            out.append(c)
        return out

    def _store(self, graphs: Sequence[str] | None = None, named: Sequence[str] | None = None,
               write_graph: str = INSTANCES_GRAPH) -> QuadStore:
        all_cs = self._cs(GRAPHS)
        db = self._connection()
        return QuadStore(self._qs, self._graph_cs,
                         default_cs=self._cs(graphs) if graphs is not None else all_cs,
                         named_cs=self._cs(named) if named is not None else all_cs,
                         write_c=self._cs([write_graph])[0], db=db,
                         read_only=db is not self._db)

    def _connection(self):
        """What the calling thread reads through: its read's own connection, or (writer
        thread, in-memory store, no read) owlready2's."""
        reader = self._readers.current() if self._readers is not None else None
        return reader if reader is not None else self._db

    # ---- transactions ----
    def transaction(self):
        """Writes inside ``with kb.transaction():`` commit together or not at all (a kill -9
        leaves none of them); nested transactions join the outermost."""
        return self._write()

    @contextmanager
    def _write(self) -> Iterator[None]:
        """One write transaction: commit on success, roll back on any exception. Nested
        uses join the outermost transaction (only it commits)."""
        self._check_open()
        if not self._lock.acquire_write():  # nested: part of the outermost transaction
            try:
                yield
            finally:
                self._lock.release_write()
            return
        try:
            self._check_open()  # closed while this waited
            if self._lock_file:
                fcntl.flock(self._lock_file, fcntl.LOCK_EX)
            self._revisions_changed = self._asserted_written = wrote_asserted = False
            self._terms_written = wrote_terms = False
            try:
                if self._db.in_transaction:  # e.g. owlready2 left one open: start clean
                    self._db.commit()
                yield
                self._db.commit()
                if self._revisions_changed:
                    self._revisions = revision.read(self._db)
                wrote_asserted, wrote_terms = self._asserted_written, self._terms_written
            except BaseException:
                self._db.rollback()
                raise
            finally:
                if self._lock_file:
                    fcntl.flock(self._lock_file, fcntl.LOCK_UN)
        finally:
            self._lock.release_write()
        auto = self.auto_reasoner
        if wrote_asserted and auto is not None:  # outside the locks: it only schedules a run
            auto.written(terminology=wrote_terms, revision=self._revisions.asserted)

    def _asserted_changed(self, terminology: bool = True) -> None:
        """Inside a write transaction: the asserted graphs changed (the inferred graph is stale
        from this transaction's commit on); ``terminology``: maybe classes or properties (see
        :meth:`wait_fresh`)."""
        revision.bump(self._db, terminology)
        self._revisions_changed = self._asserted_written = True
        self._terms_written = self._terms_written or terminology

    def _mark_reasoned(self, asserted: int) -> None:
        """Inside the reasoning transaction: the inferred graph now follows from ``asserted``."""
        revision.mark_reasoned(self._db, asserted)
        self._revisions_changed = True

    @contextmanager
    def _read(self, timeout_s: float | None = None) -> Iterator[None]:
        """The lock for a read (shared with other reads; see :mod:`ontology.rwlock`), and
        outside the writer thread a connection of the read's own; with ``timeout_s``,
        QueryTimeout if the lock is not had by then."""
        self._check_open()
        if not self._lock.acquire_read(timeout_s):
            raise QueryTimeout(f"the knowledge base was busy for the whole time limit of "
                               f"{timeout_s:g} s", term="timeout_s")
        try:
            self._check_open()  # closed while this waited
            if self._readers is None or self._lock.is_writer():
                yield
            else:
                with self._readers.reading():
                    yield
        finally:
            self._lock.release_read()

    def _check_open(self) -> None:
        if self._closed:
            raise KnowledgeError("the knowledge base is closed", term="kb")

    # ---- SPARQL ----
    def query(self, sparql: str, *, default_graph_uris: Sequence[str] = (),
              named_graph_uris: Sequence[str] = (), timeout_s: float | None = None,
              init_bindings: Mapping[str, rdflib.term.Node] | None = None,
              await_inference: bool = True) -> Result:
        """Run a SPARQL 1.1 SELECT/ASK/CONSTRUCT/DESCRIBE. With neither graph list the default
        graph is the union of all graphs. ``init_bindings`` pre-binds variables (the safe way
        to pass parameters). A heavy query is stopped by ``timeout_s`` (QueryTimeout). A query
        that sees the inferred graph first waits until changed class or property axioms are
        reasoned over (:meth:`wait_fresh` ``terminology_only``: this module's own queries
        find types through ``rdfs:subClassOf*`` paths), unless ``await_inference`` is False.
        For every entailment of every write, call :meth:`wait_fresh` first, as the SPARQL
        endpoint does."""
        if not isinstance(sparql, str):
            raise KnowledgeError("sparql must be a string", term="sparql")
        _sparql.check_timeout(timeout_s)
        parsed = _sparql.parse_query(sparql)
        from_default, from_named, parsed = _sparql.split_dataset(parsed)
        if default_graph_uris or named_graph_uris:  # the protocol's dataset overrides FROM
            # as with FROM / FROM NAMED, the part not given is empty (SPARQL 1.1 §13.2)
            default, named = list(default_graph_uris), list(named_graph_uris)
        elif from_default is not None or from_named is not None:
            default, named = from_default, from_named  # as SPARQL: unnamed parts are empty
        else:
            default = named = None
        if await_inference and (self._sees_inferred(default) or self._sees_inferred(named)):
            self.wait_fresh(terminology_only=True)
        started = time.monotonic()
        # The wait for the lock (a write holding it) counts: a query given up at its limit
        # used to run in full once it got the lock, after its caller had been told it timed
        # out, and such queries piled up behind every long write.
        with self._read(timeout_s):
            store = self._store(default, named)
            native = self._world if default is None and named is None else None
            bindings = {rdflib.Variable(k): v for k, v in (init_bindings or {}).items()}
            left = None if timeout_s is None else timeout_s - (time.monotonic() - started)
            if left is not None and left <= 0:
                raise QueryTimeout(f"query exceeded its time limit of {timeout_s} s",
                                   term="timeout_s")
            with _sparql.deadline_guard(store, self._connection(), left):
                return _sparql.run_query(store, parsed, init_bindings=bindings,
                                         native_world=native, text=sparql)

    def update(self, sparql: str, *, timeout_s: float | None = None,
               init_bindings: Mapping[str, rdflib.term.Node] | None = None,
               using_graph_uris: Sequence[str] = (),
               using_named_graph_uris: Sequence[str] = (),
               slow_max_chars: int | None = None) -> None:
        """Run a SPARQL 1.1 Update in one transaction (all or nothing). Triples inserted
        without ``GRAPH`` go to the instances graph; deletes without ``GRAPH`` act on all.
        ``using_graph_uris`` (the protocol's ``using-graph-uri``) makes the merge of those
        graphs the default graph of every ``WHERE``; ``using_named_graph_uris`` is refused.
        INSERT DATA / DELETE DATA requests are parsed by a fast parser of their own; any
        other update longer than ``slow_max_chars`` raises UpdateTooLarge unparsed."""
        if using_named_graph_uris:
            raise KnowledgeError("using-named-graph-uri is not supported: use GRAPH in the "
                                 "WHERE clause", term="using-named-graph-uri")
        if not isinstance(sparql, str):
            raise KnowledgeError("sparql must be a string", term="sparql")
        parsed = _sparql.parse_update(sparql, slow_max_chars=slow_max_chars)
        _sparql.check_update(parsed, using_graph_uris)
        bindings = {rdflib.Variable(k): v for k, v in (init_bindings or {}).items()}
        if _sparql.reads_store(parsed):  # its WHERE may match inferred triples
            self.wait_fresh()
        with self._write():
            store = self._store()
            with _sparql.deadline_guard(store, self._db, timeout_s):
                _sparql.run_update(store, parsed, bindings)
            # A write to the inferred graph alone (INSERT DATA into it, CLEAR GRAPH) marks
            # it stale too: it is rebuilt from the asserted graphs, and meanwhile nobody is
            # told it is the reasoner's result.
            if store.touched & set(self._cs((*ASSERTED_GRAPHS, INFERRED_GRAPH))):
                # Only an update that may have changed class or property axioms makes REST
                # reads wait for the reasoner (wait_fresh's terminology_only): labels and
                # facts by INSERT DATA used to hold /actors up for the whole run (27 s after
                # 20,000 triples).
                self._asserted_changed(terminology=store.axioms_touched)

    def add_triples(self, triples: Sequence[tuple], graph: str = INSTANCES_GRAPH,
                    remove: Sequence[tuple] = ()) -> None:
        """Remove then add rdflib triples in one transaction (the building block of CRUD,
        state and seeding). A ``None`` in a removal pattern is a wildcard."""
        with self._write():
            store = self._store(write_graph=graph)
            ctx = rdflib.URIRef(graph)
            asserted = graph in ASSERTED_GRAPHS and bool(triples or remove)
            # looked up before the removals, which may match axioms through wildcards
            terms = asserted and (graph == ONTOLOGY_GRAPH or
                                  _terminological(store, ctx, triples, remove))
            for t in remove:
                store.remove(t, ctx)
            for t in triples:
                store.add(t, ctx)
            if asserted:
                self._asserted_changed(terms)

    def load_ontology(self, source: str | os.PathLike, *, format: str | None = None,
                      graph: str = ONTOLOGY_GRAPH) -> int:
        """Parse an ontology file (Turtle, RDF/XML, N-Triples...) into ``graph``; returns the
        number of triples. A malformed file raises KnowledgeError and loads nothing."""
        g = rdflib.Graph()
        try:
            g.parse(os.fspath(source), format=format or rdflib.util.guess_format(os.fspath(source)))
        except Exception as exc:
            raise KnowledgeError(f"malformed ontology {os.fspath(source)!r}: {exc}",
                                 term=os.fspath(source)) from exc
        self.add_triples(list(g), graph=graph)
        return len(g)

    def clear_inferred(self) -> None:
        with self._write():
            self._store().remove_graph(rdflib.URIRef(INFERRED_GRAPH))
