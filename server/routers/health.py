"""``/health``: liveness for the compose healthcheck, which reasoner ran, and whether the
inferred graph is fresh. It never waits for the knowledge base's lock (a long write may hold
it): the inference state comes from what this process last saw."""
from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import Any

from fastapi import APIRouter, Depends

from server.deps import get_kb
from server.schemas.health import Health

router = APIRouter(tags=["service"])

try:
    _VERSION = version("cassia")
except PackageNotFoundError:  # running from a source tree that was never installed
    _VERSION = "0+unknown"


@router.get("/health", response_model=Health, summary="Service health")
async def health(kb: Any = Depends(get_kb)) -> Health:
    status = getattr(kb, "inference_status", None)
    return Health(status="ok", reasoner=getattr(kb, "reasoner_used", None), version=_VERSION,
                  inference=status() if status is not None else None)
