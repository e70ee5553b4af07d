"""The app's lifespan: open the knowledge base, start the other long-lived parts, and undo
both in reverse order on shutdown.

Other parts of the service that run for the app's lifetime (device adapters, the execution
runner) are *startables*: a factory ``(app) -> Startable`` named in :data:`STARTABLES` as
``"module:function"``, one line each. They start after the knowledge base is open (so they can
use ``app.state.kb``) and stop before it closes. If one fails to start, the ones already
started are stopped and the knowledge base is closed before the error propagates.
"""
from __future__ import annotations

import fcntl
import importlib
import logging
from collections.abc import AsyncIterator, Callable, Iterator
from contextlib import asynccontextmanager, contextmanager
from pathlib import Path
from typing import Protocol

from fastapi import FastAPI

from server.auth import ensure_api_token, install_redaction, remove_redaction
from server.knowledge import KnowledgeBaseLike, run_blocking
from server.settings import Settings
from server.suitability_cache import SUITABILITY_DIR, drop_dead_temporaries

log = logging.getLogger("server.lifespan")

# One "module:factory" per line; each factory is called as factory(app) -> Startable.
STARTABLES: tuple[str, ...] = (
    "server.devices.service:startable",  # device adapters -> app.state.devices
    "server.records:startable",  # saved requests/executions -> app.state.records
    "server.executions:startable",  # execution runner -> app.state.executions
    "server.plan_pool:startable",  # POST /plans' worker processes -> app.state.plan_pool
)


class Startable(Protocol):
    """A part that runs for the app's lifetime."""

    async def start(self) -> None: ...

    async def stop(self) -> None: ...


def load_factory(spec: str) -> Callable[[FastAPI], Startable]:
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name)


LOCK_FILE = "service.lock"  # in the data directory: held by the one service using it


class DataDirInUse(RuntimeError):
    """Another service (process) already serves from this data directory."""


@contextmanager
def data_dir_lock(settings: Settings) -> Iterator[None]:
    """Hold ``DATA_DIR/service.lock`` (an exclusive ``flock``) for the service's lifetime. A
    second service on the same data directory is refused at startup: it would restore the
    first one's running executions as ``interrupted`` and overwrite their records, and each
    would list different requests. The kernel drops the lock when the holder dies, even by
    ``kill -9``, so a restart never needs a manual repair."""
    data_dir = Path(settings.data_dir)
    data_dir.mkdir(parents=True, exist_ok=True)
    path = data_dir / LOCK_FILE
    with open(path, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise DataDirInUse(f"another Cassia service is already using the data directory "
                               f"{data_dir} (it holds {path}); stop it or use another "
                               "data directory") from None
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def make_lifespan(settings: Settings, open_kb: Callable[[Settings], KnowledgeBaseLike],
                  extra: tuple[Callable[[FastAPI], Startable], ...] = ()):
    """The lifespan context for :func:`server.app.create_app`."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        with data_dir_lock(settings):
            async with _lifespan(app):
                yield

    @asynccontextmanager
    async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
        # Under the data directory's lock: no build of another service is writing there.
        drop_dead_temporaries(Path(settings.data_dir) / SUITABILITY_DIR)
        token, token_file = ensure_api_token(settings)
        app.state.api_token = token
        app.state.api_token_file = token_file
        redactor = install_redaction(token)
        try:
            app.state.kb = await run_blocking(open_kb, settings)
            started: list[Startable] = []
            try:
                for factory in (*map(load_factory, STARTABLES), *extra):
                    part = factory(app)
                    await part.start()
                    started.append(part)
                app.state.startables = started
                yield
            finally:
                for part in reversed(started):
                    try:
                        await part.stop()
                    except Exception:  # one failing part must not keep the others running
                        log.exception("stopping %r failed", part)
                await run_blocking(app.state.kb.close)
        finally:
            remove_redaction(redactor)

    return lifespan
