"""Which asserted facts the inferred graph was built from: two counters in the store's file.

``asserted`` goes up with every write to the asserted graphs (ontology, instances); a reasoning
run stores the ``asserted`` value it read as ``inferred``. The inferred graph is fresh when the
two are equal. Both are rows of a table of the same SQLite file and change inside the write or
reasoning transaction they describe, so they can never disagree with the facts: a ``kill -9``
after a write but before its reasoning leaves the store visibly stale for the next process, and
a write landing after a run's snapshot leaves it stale too (a plain "stale" flag, cleared when
a run ends, would have been wrong in both cases).
"""
from __future__ import annotations

import sqlite3
from dataclasses import dataclass
from datetime import datetime, timezone

TABLE = "cassia_inference"


@dataclass(frozen=True)
class Revisions:
    """The counters, and when the inferred graph was last built (None: never, as far as the
    store knows)."""

    asserted: int
    inferred: int
    reasoned_at: datetime | None

    @property
    def fresh(self) -> bool:
        return self.asserted == self.inferred


def exists(db: sqlite3.Connection) -> bool:
    return db.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name=?",
                      (TABLE,)).fetchone() is not None


def create(db: sqlite3.Connection) -> None:
    """Add the table (inside a write transaction). A store older than it starts *stale*:
    whether its inferred graph matches its asserted facts is unknown, so it is reasoned once
    more rather than trusted."""
    db.execute(f"CREATE TABLE IF NOT EXISTS {TABLE} (asserted INTEGER NOT NULL, "
               "inferred INTEGER NOT NULL, reasoned_at TEXT)")
    if db.execute(f"SELECT COUNT(*) FROM {TABLE}").fetchone()[0] == 0:
        db.execute(f"INSERT INTO {TABLE} VALUES (1, 0, NULL)")


def read(db: sqlite3.Connection) -> Revisions:
    asserted, inferred, at = db.execute(
        f"SELECT asserted, inferred, reasoned_at FROM {TABLE}").fetchone()
    return Revisions(asserted, inferred, datetime.fromisoformat(at) if at else None)


def bump(db: sqlite3.Connection) -> None:
    """The asserted graphs changed (inside that write's transaction)."""
    db.execute(f"UPDATE {TABLE} SET asserted = asserted + 1")


def mark_reasoned(db: sqlite3.Connection, asserted: int) -> None:
    """The inferred graph now holds what follows from revision ``asserted`` (inside the
    reasoning transaction)."""
    db.execute(f"UPDATE {TABLE} SET inferred = ?, reasoned_at = ?",
               (asserted, datetime.now(timezone.utc).isoformat()))
