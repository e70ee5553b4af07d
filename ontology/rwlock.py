"""A readers-writer lock for the knowledge base: reads share it, a write has it alone.

- Re-entrant: a thread may nest reads; the writer thread may nest writes and reads (its reads
  see its own uncommitted writes, so they must not wait for it to finish).
- Writer preference: once a writer waits, no *new* reader gets in, so a stream of reads
  cannot keep a write out for ever. A thread that already holds a read still re-enters it
  (it would otherwise wait for a writer that waits for it).
- No upgrades: a thread that holds a read and asks for the write lock gets RuntimeError at
  once; waiting would deadlock (the writer waits for the readers, this reader for itself).
- ``shared_reads=False`` makes reads exclusive too (one thread at a time, readers and the
  writer alike), with the same rules otherwise: for a store that can only be read through
  one connection (an in-memory SQLite database cannot be opened twice).
"""
from __future__ import annotations

import threading


class LockUpgradeError(RuntimeError):
    """A thread holding a read asked for the write lock."""


class ReadWriteLock:
    """See the module docstring. ``acquire_*`` / ``release_*`` pair up per thread."""

    def __init__(self, *, shared_reads: bool = True) -> None:
        self.shared_reads = shared_reads
        self._cond = threading.Condition(threading.Lock())
        self._readers: dict[int, int] = {}  # thread id -> how deep it holds its read
        self._writer: int | None = None
        self._write_depth = 0  # the writer's writes and reads, nested
        self._writers_waiting = 0
        self._readers_waiting = 0

    def is_writer(self) -> bool:
        """Whether the calling thread holds the write lock."""
        return self._writer == threading.get_ident()

    def waiting(self) -> tuple[int, int]:
        """How many threads wait for a read and for the write lock (for diagnostics)."""
        with self._cond:
            return self._readers_waiting, self._writers_waiting

    def acquire_read(self, timeout_s: float | None = None) -> bool:
        """Take a read; False when ``timeout_s`` passed first (None: wait as long as needed)."""
        me = threading.get_ident()
        with self._cond:
            if self._writer == me:
                self._write_depth += 1
                return True
            if me in self._readers:
                self._readers[me] += 1
                return True
            self._readers_waiting += 1
            try:
                if not self._wait(lambda: self._writer is None and not self._writers_waiting
                                  and (self.shared_reads or not self._readers), timeout_s):
                    return False
            finally:
                self._readers_waiting -= 1
            self._readers[me] = 1
            return True

    def release_read(self) -> None:
        me = threading.get_ident()
        with self._cond:
            if self._writer == me:
                self._write_depth -= 1
                return
            depth = self._readers.get(me)
            if depth is None:
                raise RuntimeError("release_read() by a thread that holds no read")
            if depth > 1:
                self._readers[me] = depth - 1
                return
            del self._readers[me]
            self._cond.notify_all()

    def acquire_write(self) -> bool:
        """Take the write lock; True when this is the thread's outermost write (it must then
        begin the transaction), False when it joins a write it already holds."""
        me = threading.get_ident()
        with self._cond:
            if self._writer == me:
                self._write_depth += 1
                return False
            if me in self._readers:
                raise LockUpgradeError(
                    "a write was asked for inside a read of the knowledge base (lock upgrade): "
                    "it would wait for itself; do the write outside the read, or read inside a "
                    "transaction (kb.transaction()) instead")
            self._writers_waiting += 1
            try:
                self._wait(lambda: self._writer is None and not self._readers, None)
            finally:
                self._writers_waiting -= 1
                # readers held back by this wait may go if it ended without the lock
                self._cond.notify_all()
            self._writer, self._write_depth = me, 1
            return True

    def release_write(self) -> None:
        with self._cond:
            if self._writer != threading.get_ident():
                raise RuntimeError("release_write() by a thread that does not hold the lock")
            self._write_depth -= 1
            if self._write_depth == 0:
                self._writer = None
                self._cond.notify_all()

    def _wait(self, ready, timeout_s: float | None) -> bool:
        """Wait (holding ``_cond``) until ``ready()``; False on timeout."""
        return self._cond.wait_for(ready, None if timeout_s is None else max(timeout_s, 0.0))
