"""Connections for concurrent reads of the store's SQLite file, and the time limit of a read.

Reads share the knowledge base's lock (:mod:`ontology.rwlock`), but not owlready2's one
connection: CPython's ``sqlite3`` calls SQLite functions (``sqlite3_column_*``,
``sqlite3_reset``, ``sqlite3_progress_handler``) with the GIL held, and in SQLite's serialized
mode they wait for the connection's mutex; a thread inside ``sqlite3_step`` holds that mutex
and needs the GIL for a Python callback (the progress handler of :class:`deadline_guard`, an
SQL function of owlready2's SPARQL), so two threads on one connection can deadlock. Each
concurrent read therefore takes a connection of its own from a :class:`ReaderPool`.

A read runs in one SQLite read transaction: it sees one committed state of the file, also
while another process (``cassia kb --data``) writes. Only committed data: the knowledge base's
writers commit before they release the lock, and the writer thread itself reads through the
main connection (it must see its own uncommitted writes). Reader connections are
``query_only``: a write through one fails instead of taking a lock nobody releases.
"""
from __future__ import annotations

import sqlite3
import threading
import time
import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from types import SimpleNamespace

from .errors import KnowledgeError, QueryTimeout

_PROGRESS_STEPS = 2000  # SQLite VM instructions between deadline checks
_IDLE_MAX = 8  # idle connections kept open for later reads
_PRUNE_AT = 512  # tracked cursors before the dead ones are dropped from the list


class ReaderConnection:
    """One SQLite connection for reads. :meth:`execute` as ``sqlite3.Connection``'s; the
    cursors it hands out are closed when the read ends: a cursor left half-read would keep
    its statement, and so SQLite's shared lock on the file, and every later commit would
    fail with "database is locked" after the busy timeout."""

    def __init__(self, path: str, busy_timeout_s: float, world) -> None:
        self.db = sqlite3.connect(path, isolation_level=None, check_same_thread=False,
                                  timeout=busy_timeout_s)
        try:
            # as owlready2 sets up its own connection (triplelite.Graph): its compiled SPARQL
            # joins the TEMP table "one" and calls its Python SQL functions
            self.db.execute("PRAGMA mmap_size = 30000000000")
            self.db.execute("PRAGMA temp_store = memory")
            self.db.execute("CREATE TEMP TABLE one (i INTEGER)")
            self.db.execute("INSERT INTO one VALUES (1)")
            _register_sparql_functions(self.db, world)
            self.db.execute("PRAGMA query_only = ON")
        except BaseException:
            self.db.close()
            raise
        self._cursors: list[weakref.ref] = []

    def execute(self, sql: str, args=()) -> sqlite3.Cursor:
        cursor = self.db.execute(sql, args)
        if len(self._cursors) >= _PRUNE_AT:
            self._cursors = [ref for ref in self._cursors if ref() is not None]
        self._cursors.append(weakref.ref(cursor))
        return cursor

    def set_progress_handler(self, handler, steps: int) -> None:
        self.db.set_progress_handler(handler, steps)

    def begin(self) -> None:
        self.db.execute("BEGIN")

    def end(self) -> None:
        """Close the read's cursors and end its transaction."""
        cursors, self._cursors = self._cursors, []
        for ref in cursors:
            cursor = ref()
            if cursor is not None:
                cursor.close()
        if self.db.in_transaction:
            self.db.execute("ROLLBACK")

    def close(self) -> None:
        self.db.close()


class _FunctionHost:
    """What owlready2's SQL functions (``register_python_builtin_functions``) ask of a world,
    for a reader connection: its ``graph.db`` is that connection, the rest is the world's. A
    read cannot create blank nodes (``BNODE()`` writes one)."""

    def __init__(self, world, db: sqlite3.Connection) -> None:
        self._world = world
        self.graph = SimpleNamespace(db=db)

    @property
    def _nb_sparql_call(self) -> int:  # owlready2's now() and bnode() reset per query by it
        return getattr(self._world, "_nb_sparql_call", 0)

    @_nb_sparql_call.setter
    def _nb_sparql_call(self, value: int) -> None:
        pass  # the world's own counter stays the one counter

    @property
    def _entities(self):
        return self._world._entities

    def new_blank_node(self) -> int:
        raise KnowledgeError("BNODE() cannot be evaluated in a read", term="BNODE")


def _register_sparql_functions(db: sqlite3.Connection, world) -> None:
    from owlready2.sparql.func import register_python_builtin_functions
    register_python_builtin_functions(_FunctionHost(world, db))


class ReaderPool:
    """Reader connections to one SQLite file, opened when first needed and reused. A thread
    keeps the connection of its outermost read for the reads nested in it."""

    def __init__(self, path: str, busy_timeout_s: float, world) -> None:
        self._path, self._busy_timeout_s, self._world = path, busy_timeout_s, world
        self._idle: list[ReaderConnection] = []
        self._guard = threading.Lock()
        self._local = threading.local()
        self._closed = False

    def current(self) -> ReaderConnection | None:
        """The connection of the calling thread's read, if it is in one."""
        return getattr(self._local, "conn", None)

    @contextmanager
    def reading(self) -> Iterator[ReaderConnection]:
        """A read transaction on a connection of the pool, for the duration."""
        conn = self.current()
        if conn is not None:
            yield conn
            return
        conn = self._take()
        self._local.conn = conn
        try:
            conn.begin()
            yield conn
        finally:
            self._local.conn = None
            self._give_back(conn)

    def _take(self) -> ReaderConnection:
        with self._guard:
            if self._closed:
                raise KnowledgeError("the knowledge base is closed", term="kb")
            if self._idle:
                return self._idle.pop()
        return ReaderConnection(self._path, self._busy_timeout_s, self._world)

    def _give_back(self, conn: ReaderConnection) -> None:
        try:
            conn.end()
        except sqlite3.Error:
            conn.close()  # a broken connection is not reused
            return
        with self._guard:
            if not self._closed and len(self._idle) < _IDLE_MAX:
                self._idle.append(conn)
                return
        conn.close()

    def close(self) -> None:
        """Close the idle connections; the knowledge base's lock guarantees no read runs."""
        with self._guard:
            self._closed = True
            idle, self._idle = self._idle, []
        for conn in idle:
            conn.close()


def check_timeout(timeout_s: float | None) -> None:
    """KnowledgeError unless ``timeout_s`` is None or a positive number of seconds."""
    if timeout_s is not None and (isinstance(timeout_s, bool) or not isinstance(
            timeout_s, (int, float)) or not timeout_s > 0):
        raise KnowledgeError(f"timeout_s must be a positive number, not {timeout_s!r}",
                             term="timeout_s")


class deadline_guard:
    """Context manager: set ``store.deadline`` and an SQLite progress handler on ``db`` (the
    connection the store reads through: each read's limit stops only that read) for the
    duration. A statement interrupted by the handler surfaces as :class:`QueryTimeout`."""

    def __init__(self, store, db: sqlite3.Connection, timeout_s: float | None) -> None:
        check_timeout(timeout_s)
        self.store, self.db, self.timeout_s = store, db, timeout_s

    def __enter__(self):
        if self.timeout_s is not None:
            deadline = time.monotonic() + self.timeout_s
            self.store.deadline = deadline
            self.db.set_progress_handler(lambda: int(time.monotonic() > deadline),
                                         _PROGRESS_STEPS)
        return self

    def __exit__(self, exc_type, exc, tb):
        if self.timeout_s is not None:
            self.db.set_progress_handler(None, _PROGRESS_STEPS)
            self.store.deadline = None
            if exc_type is not None and exc_type.__name__ == "OperationalError" \
                    and "interrupt" in str(exc):
                raise QueryTimeout(f"query exceeded its time limit of {self.timeout_s} s",
                                   term="timeout_s") from exc
        return False
