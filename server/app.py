"""The FastAPI application: :func:`create_app` composes the knowledge base, planner and
simulator behind thin routers (the paper's §3 service module).

Run it with ``cassia serve`` or ``uvicorn --factory --http h11 server.app:create_app``
(uvicorn's default httptools protocol drops the body of a request offering an h2c upgrade,
as Java's HttpClient does: see clients/cli/serve.py).
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import anyio
from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from server.errors import install_handlers
from server.knowledge import KnowledgeBaseLike, open_knowledge_base
from server.lifespan import Startable, make_lifespan
from server.limits import BodyLimit, HeadAsGet
from server.routers import (executions, graph_store, health, plans, requests, resources,
                            services, sparql, state, suitability, token)
from server.schemas.problem import Problem
from server.settings import Settings

# Routers, in the order they appear in the docs. A new resource adds its module here.
ROUTERS = (health.router, token.router, *resources.ROUTERS, state.router, services.router,
           requests.router, executions.router, plans.router, sparql.router, graph_store.router,
           suitability.router)

# Worker threads for SPARQL queries, apart from the default pool (where REST reads run beside
# a query: reads share the knowledge base's lock). One: a query's evaluation is Python under
# the GIL, so heavy queries at once would only split the processor, each running out its time
# limit with less done. A query waits for this thread within its time limit, and one whose
# time ran out waiting never starts (queued queries once ran their whole limit after their
# clients had been answered 503).
SPARQL_THREADS = 1

# The web page (clients/web): static files, no build step; index at "/", the rest under /web.
WEB_DIR = Path(__file__).resolve().parents[1] / "clients" / "web"


def create_app(settings: Settings | None = None, *,
               open_kb: Callable[[Settings], KnowledgeBaseLike] = open_knowledge_base,
               startables: tuple[Callable[[FastAPI], Startable], ...] = ()) -> FastAPI:
    """The service app. ``open_kb`` opens the knowledge base in the lifespan (default: the
    embedded ``ontology.KnowledgeBase`` in ``settings.data_dir``); ``startables`` are extra
    lifetime parts besides :data:`server.lifespan.STARTABLES`."""
    settings = settings or Settings()
    app = FastAPI(
        title="Cassia",
        summary="Capability-aware service scheduling for intelligent assistive environments.",
        version="0.1.0",
        lifespan=make_lifespan(settings, open_kb, startables),
        responses={"default": {"model": Problem, "description": "An RFC 9457 problem.",
                               "content": {"application/problem+json": {}}}},
    )
    app.state.settings = settings
    app.state.sparql_limiter = anyio.CapacityLimiter(SPARQL_THREADS)
    app.state.requests = {}  # service requests by id, for the app's lifetime
    app.state.proposal_answers = {}  # proactive offer id -> accepted / declined
    app.state.answering = anyio.Lock()  # one answer to a proactive offer at a time
    install_handlers(app)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["*"], allow_headers=["*"])
    app.add_middleware(HeadAsGet)  # outermost: HEAD is GET for everything inside
    for router in ROUTERS:
        app.include_router(router)
    if WEB_DIR.is_dir():
        app.mount("/web", StaticFiles(directory=WEB_DIR), name="web")
        app.add_api_route("/", lambda: FileResponse(WEB_DIR / "index.html"),
                          include_in_schema=False)
    return app
