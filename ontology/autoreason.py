"""Keeping the inferred graph fresh while a service runs: re-reason after writes, coalesced,
and let reads wait for it (read-your-writes).

Why this shape:

- *Freshness is a pair of counters in the store* (:mod:`ontology.revision`), changed in the
  same transactions as the facts and the reasoning result: never a flag in memory that a
  ``kill -9`` loses or that a write landing after a run's snapshot would wrongly clear. On start
  a stale store (a write whose run never came) is reasoned at once.
- *Writes only schedule.* A run starts once no write came for ``delay_s`` (a burst of writes
  costs one run, not one each), and at the latest ``max_delay_s`` after the first write it
  has to cover (a steady stream of writes still gets reasoned).
- *Reads that see the inferred graph wait* (:meth:`KnowledgeBase.wait_fresh` from ``query``,
  ``select`` and updates with a WHERE): they start the pending run at once and wait, up to
  ``wait_s``, for a run that covers the writes committed before the read began (not for later
  ones: a steady stream of writes cannot keep a read waiting run after run), then answer on
  the last inferred graph. Reads inside a write transaction
  do not wait (they see the transaction's own state and no run can start before it commits),
  so a write's own validation never forces a run.
- *A failed run* (HermiT finds the ontology inconsistent) rolls back, so the last inferred
  graph stays; the error is reported by :meth:`status` and reads stop waiting for that
  revision. The next write schedules another try.

One background thread runs the reasoner. A run holds the knowledge base's locks only to take
its snapshot and to write its result (about 0.1 s of a second's run with the kitchen; see
:mod:`ontology.reasoning`), so reads and writes go on while it computes. The condition below
is never held while taking the knowledge base's lock, so the two cannot deadlock.
"""
from __future__ import annotations

import logging
import threading
import time
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .kb import KnowledgeBase

log = logging.getLogger("ontology.autoreason")


class AutoReasoner:
    """Debounced background reasoning over one knowledge base; see the module docstring.
    Made and started by :meth:`KnowledgeBase.auto_reason`, stopped by its ``close``."""

    def __init__(self, kb: KnowledgeBase, *, delay_s: float, max_delay_s: float,
                 wait_s: float) -> None:
        if min(delay_s, max_delay_s, wait_s) < 0:
            raise ValueError("delays must not be negative")
        self._kb = kb
        self.delay_s, self.max_delay_s, self.wait_s = delay_s, max_delay_s, wait_s
        self._cond = threading.Condition()
        self._first_write: float | None = None  # monotonic times of the writes not yet
        self._last_write: float | None = None  # covered by a scheduled run
        self._urgent = False  # a reader waits (or the store was stale on start): run now
        self._running = False
        self._stopped = False
        self._failed_revision: int | None = None  # the asserted revision the last run failed on
        # The asserted revision of the last write that may have changed class or property
        # axioms (see KnowledgeBase.wait_fresh's terminology_only), as the store kept it: a
        # restart after a write of plain facts (kill -9 before its run, or a device's
        # announcement) does not hold every REST read up for the whole first run.
        self.terminology_revision = kb.revisions().terminology
        self.runs = 0  # reasoner runs started by this object
        self.last_error: str | None = None  # of the last run; None once one succeeds
        self._thread = threading.Thread(target=self._loop, name="cassia-reasoner", daemon=True)

    def start(self) -> None:
        if not self._kb.revisions().fresh:  # e.g. killed after a write, before its run
            self._urgent = True
        self._thread.start()

    def stop(self) -> None:
        """Stop after the run in progress, if any (its transaction is committed whole)."""
        with self._cond:
            self._stopped = True
            self._cond.notify_all()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join()

    def written(self, terminology: bool = True, revision: int = 0) -> None:
        """A write to the asserted graphs was committed (as asserted ``revision``; it may
        have changed class or property axioms: ``terminology``): schedule a run."""
        now = time.monotonic()
        if terminology:
            self.terminology_revision = max(self.terminology_revision, revision)
        with self._cond:
            if self._first_write is None:
                self._first_write = now
            self._last_write = now
            self._cond.notify_all()

    def wait_fresh(self) -> bool:
        """Run the pending reasoning now and wait for it (see :meth:`KnowledgeBase.wait_fresh`).
        False when the wait ended without a fresh inferred graph (a failed run, stopped, or
        ``wait_s`` passed): the caller then reads the last one."""
        if threading.current_thread() is self._thread:
            return True
        # The writes to see, read from the store: another process's writes count too.
        target = self._kb.revisions().asserted
        deadline = time.monotonic() + self.wait_s
        with self._cond:
            while not self._covered(target):
                if self._stopped:
                    return False
                if not self._running:
                    self._urgent = True
                    self._cond.notify_all()
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    log.warning("the inferred graph is still being rebuilt after %.1f s; "
                                "answering on the last one", self.wait_s)
                    return False
                self._cond.wait(remaining)
            return self._kb.last_revisions.inferred >= target

    def status(self) -> dict[str, Any]:
        with self._cond:
            pending = self._urgent or self._running or self._first_write is not None
        return {"pending": pending, "runs": self.runs, "last_error": self.last_error}

    # ---- the background thread ----
    def _covered(self, target: int) -> bool:
        """Whether a run covered asserted revision ``target``: the inferred graph was built
        from it or a later one, or the last run failed on it or later (waiting for another
        would not help; the next write schedules one)."""
        failed = self._failed_revision
        return self._kb.last_revisions.inferred >= target or (failed is not None and
                                                               failed >= target)

    def _due(self) -> float | None:
        """When the next run should start (monotonic time), None when none is scheduled."""
        if self._urgent:
            return 0.0
        if self._first_write is None or self._last_write is None:
            return None
        return min(self._last_write + self.delay_s, self._first_write + self.max_delay_s)

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._stopped:
                    due = self._due()
                    if due is not None and due <= time.monotonic():
                        break
                    self._cond.wait(None if due is None else due - time.monotonic())
                if self._stopped:
                    return
                # Writes from here on come after the run's snapshot: they schedule the next one.
                self._urgent = False
                self._first_write = self._last_write = None
                self._running = True
            try:
                self._run()
            except Exception:  # e.g. the store failing: the thread must outlive it
                log.exception("reasoning failed")
            finally:
                with self._cond:
                    self._running = False
                    self._cond.notify_all()

    def _run(self) -> None:
        before = self._kb.revisions()
        if before.fresh:  # e.g. a write another run already covered
            return
        self.runs += 1
        try:
            used = self._kb.reason()
        except Exception as exc:  # the service goes on with the last inferred graph
            cause = f" ({exc.__cause__})" if exc.__cause__ and str(exc.__cause__) else ""
            self.last_error = f"{exc}{cause}"
            self._failed_revision = before.asserted
            log.warning("reasoning over revision %d failed; the inferred graph stays at "
                        "revision %d: %s", before.asserted, before.inferred, self.last_error)
        else:
            self.last_error = None
            self._failed_revision = None
            log.info("reasoned over revision %d with %s", self._kb.last_revisions.inferred, used)
