"""The inference side of :class:`ontology.KnowledgeBase` (a base class of it): running the
reasoner, whether the inferred graph is fresh (the store's revision counters,
:mod:`ontology.revision`), and the automatic reasoning of the service
(:mod:`ontology.autoreason`). It uses the knowledge base's lock and connections."""
from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from . import revision
from .errors import KnowledgeError
from .revision import Revisions
from .vocab import INFERRED_GRAPH

if TYPE_CHECKING:
    from .autoreason import AutoReasoner

REASONERS = ("auto", "hermit", "owlrl")


class Inference:
    """Reasoning and freshness; see the module docstring."""

    def reason(self, reasoner: str = "auto") -> str:
        """Rebuild the inferred graph from the asserted graphs; returns which reasoner ran
        ("hermit" when java is on PATH, else "owlrl")."""
        from .reasoning import run_reasoner
        if reasoner == "auto":
            reasoner = self.default_reasoner
        if reasoner not in REASONERS:
            raise KnowledgeError(f"unknown reasoner {reasoner!r}; use one of {REASONERS}",
                                 term=reasoner)
        used = run_reasoner(self, reasoner)
        self.reasoner_used = used
        return used

    def refresh(self) -> str | None:
        """Reason only if static facts changed since the last run; returns which ran."""
        return self.reason() if self.stale or self.reasoner_used is None else None

    @property
    def stale(self) -> bool:
        """Whether the asserted graphs changed since the inferred graph was built (as the store
        says: writes of other processes and of earlier, killed ones count)."""
        return not self.revisions().fresh

    def revisions(self) -> Revisions:
        """The store's revision counters, read now (see :mod:`ontology.revision`)."""
        with self._read():
            self._revisions = revision.read(self._connection())
        return self._revisions

    @property
    def last_revisions(self) -> Revisions:
        """The counters as this process last read or committed them (no lock, no I/O)."""
        return self._revisions

    def auto_reason(self, *, delay_s: float = 0.5, max_delay_s: float = 10.0,
                    wait_s: float = 60.0) -> "AutoReasoner":
        """Keep the inferred graph fresh from now until :meth:`close`: writes schedule a
        reasoning run, reads that see the inferred graph wait for it (see
        :class:`ontology.autoreason.AutoReasoner` for the arguments)."""
        from .autoreason import AutoReasoner
        if self.auto_reasoner is None:
            self.auto_reasoner = AutoReasoner(self, delay_s=delay_s, max_delay_s=max_delay_s,
                                              wait_s=wait_s)
            self.auto_reasoner.start()
        return self.auto_reasoner

    def wait_fresh(self, terminology_only: bool = False) -> None:
        """Before a read that sees the inferred graph: with :meth:`auto_reason` on, wait until
        it was rebuilt over every committed write (or the run failed, or ``wait_s`` passed).
        Not inside a write transaction: its reads see its own state, and no run can start
        before it commits (the write's own validation must not force a run per write).

        ``terminology_only``: for reads that find types and capabilities through
        ``rdfs:subClassOf*`` paths themselves (the named queries of REST, offers and
        planning): they need the reasoner only for what the class and property axioms entail
        (equivalences, say), so they wait only when a write since the last run may have
        changed those; a REST create of an object then reads back at once, without a run."""
        auto = self.auto_reasoner
        if auto is not None and not self._lock.is_writer():
            if terminology_only and auto.terminology_revision <= self._revisions.inferred:
                return
            auto.wait_fresh()

    @staticmethod
    def _sees_inferred(graphs: Sequence[str] | None) -> bool:
        return graphs is None or any(str(g).rstrip("#") == INFERRED_GRAPH for g in graphs)

    def inference_status(self) -> dict:
        """Whether the inferred graph is fresh, who built it when, and the automatic
        reasoning's state, without waiting for any lock (for health checks)."""
        revs, auto = self._revisions, self.auto_reasoner
        status = {"fresh": revs.fresh, "revision": revs.asserted,
                  "inferred_revision": revs.inferred, "reasoner": self.reasoner_used,
                  "reasoned_at": revs.reasoned_at, "automatic": auto is not None}
        status.update(auto.status() if auto is not None else
                      {"pending": False, "runs": 0, "last_error": None})
        return status
