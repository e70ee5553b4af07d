"""Which asserted facts the inferred graph was built from: two counters in the store's file.

``asserted`` goes up with every write to the asserted graphs (ontology, instances); a reasoning
run stores the ``asserted`` value it read as ``inferred``. The inferred graph is fresh when the
two are equal. Both are rows of a table of the same SQLite file and change inside the write or
reasoning transaction they describe, so they can never disagree with the facts: a ``kill -9``
after a write but before its reasoning leaves the store visibly stale for the next process, and
a write landing after a run's snapshot leaves it stale too (a plain "stale" flag, cleared when
a run ends, would have been wrong in both cases). A third, ``terminology``, is the ``asserted``
value of the last write that may have changed class or property axioms, so a restart knows
whether the REST reads have to wait for the reasoner (see ``KnowledgeBase.wait_fresh``).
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
    terminology: int = 0

    @property
    def fresh(self) -> bool:
        return self.asserted == self.inferred


def exists(db: sqlite3.Connection) -> bool:
    """Whether the table is there, with every column of this version."""
    return any(name == "terminology" for _, name, *_ in
               db.execute(f"PRAGMA table_info({TABLE})"))


def create(db: sqlite3.Connection) -> None:
    """Add the table, or its ``terminology`` column (inside a write transaction). A store
    older than it starts *stale*: whether its inferred graph matches its asserted facts is
    unknown, so it is reasoned once more rather than trusted; so are its axioms (as if the
    last write had changed them)."""
    db.execute(f"CREATE TABLE IF NOT EXISTS {TABLE} (asserted INTEGER NOT NULL, "
               "inferred INTEGER NOT NULL, reasoned_at TEXT)")
    if not exists(db):
        db.execute(f"ALTER TABLE {TABLE} ADD COLUMN terminology INTEGER NOT NULL DEFAULT 0")
        db.execute(f"UPDATE {TABLE} SET terminology = asserted")
    if db.execute(f"SELECT COUNT(*) FROM {TABLE}").fetchone()[0] == 0:
        db.execute(f"INSERT INTO {TABLE} VALUES (1, 0, NULL, 1)")


def read(db: sqlite3.Connection) -> Revisions:
    asserted, inferred, at, terminology = db.execute(
        f"SELECT asserted, inferred, reasoned_at, terminology FROM {TABLE}").fetchone()
    return Revisions(asserted, inferred, datetime.fromisoformat(at) if at else None,
                     terminology)


def bump(db: sqlite3.Connection, terminology: bool) -> None:
    """The asserted graphs changed, maybe their class or property axioms (``terminology``),
    inside that write's transaction."""
    db.execute(f"UPDATE {TABLE} SET asserted = asserted + 1, terminology = "
               "CASE WHEN ? THEN asserted + 1 ELSE terminology END", (terminology,))


def mark_reasoned(db: sqlite3.Connection, asserted: int) -> None:
    """The inferred graph now holds what follows from revision ``asserted`` (inside the
    reasoning transaction)."""
    db.execute(f"UPDATE {TABLE} SET inferred = ?, reasoned_at = ?",
               (asserted, datetime.now(timezone.utc).isoformat()))
