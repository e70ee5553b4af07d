"""How the service reaches the knowledge base (``ontology.KnowledgeBase``).

The knowledge base is opened once in the app's lifespan and kept on ``app.state.kb``; routes
get it through :func:`get_kb`. Its calls block (rdflib, owlready2), so routes run them with
:func:`run_blocking`, off the event loop. With ``CASSIA_REASONING=auto`` it keeps its inferred
graph fresh by itself (:mod:`ontology.autoreason`): every read that sees that graph waits for
the rebuild after a write, so REST reads, planning and SPARQL queries see a write's entailments.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, TypeVar

import anyio.to_thread
from fastapi import Request

from ontology import STORE_FILE, KnowledgeError, QueryTimeout, SparqlSyntaxError, UpdateTooLarge

from server.settings import Settings

__all__ = ["KnowledgeBaseLike", "KnowledgeError", "QueryTimeout", "SparqlSyntaxError",
           "UpdateTooLarge", "get_kb", "open_knowledge_base", "run_blocking"]

T = TypeVar("T")

KB_FILE = STORE_FILE  # the knowledge base's SQLite file inside the data directory


class KnowledgeBaseLike(Protocol):
    """The part of ``ontology.KnowledgeBase`` the service uses."""

    reasoner_used: str | None

    def transaction(self) -> Any: ...

    def wait_fresh(self) -> None: ...

    def inference_status(self) -> dict[str, Any]: ...

    def query(self, sparql: str, *, default_graph_uris: Any = (), named_graph_uris: Any = (),
              timeout_s: float | None = None, await_inference: bool = True) -> Any: ...

    def update(self, sparql: str, *, timeout_s: float | None = None,
               slow_max_chars: int | None = None) -> None: ...

    def close(self) -> None: ...


def open_knowledge_base(settings: Settings) -> KnowledgeBaseLike:
    """Open (creating and seeding on first start) the knowledge base in ``settings.data_dir``."""
    from ontology import KnowledgeBase

    settings.data_dir.mkdir(parents=True, exist_ok=True)
    kb = KnowledgeBase.open(settings.data_dir / KB_FILE, seed=True)
    if settings.reasoning == "auto":
        kb.auto_reason(delay_s=settings.reasoning_delay_s,
                       max_delay_s=settings.reasoning_max_delay_s,
                       wait_s=settings.reasoning_wait_s)
    return kb


def get_kb(request: Request) -> KnowledgeBaseLike:
    """Dependency: the knowledge base opened by the lifespan."""
    return request.app.state.kb


async def run_blocking(func: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """Run ``func(*args, **kwargs)`` in a worker thread (never on the event loop)."""
    return await anyio.to_thread.run_sync(lambda: func(*args, **kwargs))

