"""Opening a store (:meth:`ontology.KnowledgeBase.open`): connect owlready2 to the SQLite file
(or memory), then set the store up once: its tables, graphs, the Cassia ontology, the seeded
kitchen and its first reasoning run, each a set-up step (:mod:`ontology.setup`) marked in the
transaction that did it.
"""
from __future__ import annotations

import fcntl
import os
import sqlite3
from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING

import owlready2

from . import revision, setup, upgrade
from .errors import KnowledgeError
from .store import drop_graph_headers
from .vocab import GRAPHS, INSTANCES_GRAPH, ONTOLOGY_GRAPH

if TYPE_CHECKING:
    from .kb import KnowledgeBase

ONTOLOGY_FILE = Path(__file__).with_name("cassia.ttl")
# How long an SQLite statement waits for another process's lock before it fails.
BUSY_TIMEOUT_S = 30.0


def connect(path: str | os.PathLike | None) -> tuple[owlready2.World, str | None]:
    """An owlready2 world over the file at ``path`` (created if needed; None: in memory), and
    the file's name."""
    world = owlready2.World()
    filename = os.fspath(path) if path is not None else None
    if filename is not None:
        Path(filename).parent.mkdir(parents=True, exist_ok=True)
    # exclusive=False: other processes may open the same file (owlready2 defaults to an
    # exclusive SQLite lock). Our own connection, for its busy timeout: owlready2 writes
    # its table statistics while it opens a file, and with sqlite3's default of 5 s an
    # open beside a longer write of another process failed ("database is locked").
    # Under the store's write lock (the one KnowledgeBase writes take): another process
    # creating the same new file must be done with it before this one judges it unfinished.
    with open(filename + ".lock", "a+") if filename else nullcontext() as lock:
        if filename is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)
            _discard_unfinished(filename)
        connection = None if filename is None else sqlite3.connect(
            filename, isolation_level="DEFERRED", check_same_thread=False,
            timeout=BUSY_TIMEOUT_S)
        try:
            world.set_backend(filename=filename or ":memory:", exclusive=False,
                              connection=connection)
        except sqlite3.OperationalError as exc:
            if connection is not None:
                connection.close()
            raise KnowledgeError(f"cannot open the store {filename}: {exc} (another "
                                 f"process has been writing it for over {BUSY_TIMEOUT_S:g} s)",
                                 term="store") from exc
    return world, filename


def _discard_unfinished(filename: str) -> None:
    """Empty a store file that owlready2 began to create and never finished. Its first
    ``CREATE TABLE store`` commits by itself and the rest of the set-up in one later
    transaction, so a ``kill -9`` in between (the first start's first milliseconds) left a
    file of one empty table: owlready2 took any non-empty file for a store, and every later
    open failed ("'NoneType' object is not subscriptable") until the file was deleted by
    hand. Such a file holds no data; an empty one is created afresh."""
    if not os.path.exists(filename) or os.path.getsize(filename) == 0:
        return
    db = sqlite3.connect(filename, timeout=BUSY_TIMEOUT_S)  # rolls a hot journal back
    try:
        tables = {name for (name,) in db.execute(
            "SELECT name FROM sqlite_master WHERE type = 'table'")}
        unfinished = tables <= {"store"} and (
            not tables or db.execute("SELECT COUNT(*) FROM store").fetchone()[0] == 0)
    finally:
        db.close()
    if unfinished:
        os.truncate(filename, 0)


def initialize(kb: "KnowledgeBase", seed: bool, reasoner: str) -> None:
    """Set up what the store lacks (see the module docstring); with ``seed`` also the
    evaluation kitchen, reasoned over once."""
    kb._load_graph_ids()
    drop_graph_headers(kb._qs, kb._graph_cs)  # owlready2 has just written them again
    # owlready2 writes its table statistics (ANALYZE) when it opens a store and leaves
    # that transaction open: its write lock would keep every other process from writing
    # ("database is locked") until this one wrote something.
    kb._db.commit()
    if not revision.exists(kb._db) or not setup.exists(kb._db):
        with kb._write():
            revision.create(kb._db)
            setup.create(kb._db)
    kb.revisions()
    if _needs_init(kb, seed):
        # Re-checked under the write lock: two processes opening a new file at once
        # must not both load the ontology or seed the kitchen.
        with kb._write():
            if len(kb._graph_cs) < len(GRAPHS):
                for iri in GRAPHS:
                    kb._world.get_ontology(iri)
                kb._load_graph_ids()
                drop_graph_headers(kb._qs, kb._graph_cs)
            steps = setup.done(kb._db)
            # A step is done once; a graph emptied since (by its user) stays empty.
            if setup.ONTOLOGY not in steps:
                if not kb.count(ONTOLOGY_GRAPH):
                    kb.load_ontology(ONTOLOGY_FILE)
                    upgrade.mark_loaded(kb._db, ONTOLOGY_FILE)
                setup.mark(kb._db, setup.ONTOLOGY)
            if seed and setup.INSTANCES not in steps:
                if not kb.count(INSTANCES_GRAPH):
                    from .seed import seed_kitchen
                    seed_kitchen(kb)
                    # In the seed's transaction: a kill -9 during the first start leaves
                    # an empty store (seeded again on the next open), never a seeded
                    # kitchen without its inferred graph (which no later open would
                    # rebuild).
                    kb.reason(reasoner)
                setup.mark(kb._db, setup.INSTANCES)
    upgrade.document(kb, ONTOLOGY_FILE)
    if kb.reasoner_used is None:
        from .reasoning import last_reasoner
        kb.reasoner_used = last_reasoner(kb)
    if seed and kb.reasoner_used is None and kb.count(INSTANCES_GRAPH):
        kb.reason(reasoner)  # seeded but never reasoned (a store an older version left)


def _needs_init(kb: "KnowledgeBase", seed: bool) -> bool:
    if len(kb._graph_cs) < len(GRAPHS):
        return True
    steps = setup.done(kb._db)
    return setup.ONTOLOGY not in steps or (seed and setup.INSTANCES not in steps)
