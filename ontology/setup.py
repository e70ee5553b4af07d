"""Which set-up steps a store has had (the ontology loaded, the kitchen seeded): marks in a
table of the store's own SQLite file, written in the transaction of the step they mark.

A graph found empty on open is set up only if its step was never marked. Deciding by
emptiness alone brought the seeded kitchen back after every restart of a store whose user had
emptied the instances graph on purpose (``CLEAR GRAPH``, a Graph Store ``PUT``).
"""
from __future__ import annotations

import sqlite3

TABLE = "cassia_setup"
ONTOLOGY = "ontology"    # the Cassia ontology was loaded (or the graph was found filled)
INSTANCES = "instances"  # the instances graph was seeded (or found filled)


def exists(db: sqlite3.Connection) -> bool:
    return db.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name=?",
                      (TABLE,)).fetchone() is not None


def create(db: sqlite3.Connection) -> None:
    """Add the table (inside a write transaction)."""
    db.execute(f"CREATE TABLE IF NOT EXISTS {TABLE} (step TEXT PRIMARY KEY)")


def done(db: sqlite3.Connection) -> set[str]:
    """The steps marked so far (none for a store older than the table)."""
    if not exists(db):
        return set()
    return {step for (step,) in db.execute(f"SELECT step FROM {TABLE}")}


def mark(db: sqlite3.Connection, step: str) -> None:
    """Mark ``step`` as done (inside the write transaction that did it)."""
    db.execute(f"INSERT OR IGNORE INTO {TABLE} (step) VALUES (?)", (step,))
