"""``/executions``: status, schedule and per-task progress of each execution, its live event
stream (server-sent events), and cancelling it."""
from __future__ import annotations

import json
from typing import Any

from fastapi import APIRouter, Depends, Path, Request
from sse_starlette.sse import EventSourceResponse

from server.auth import require_write_token
from server.errors import ApiError
from server.execution_record import Execution as Live
from server.executions import ExecutionRunner
from server.schemas.executions import Execution

router = APIRouter(prefix="/executions", tags=["executions"])


def get_runner(request: Request) -> ExecutionRunner:
    return request.app.state.executions


def _find(runner: ExecutionRunner, ident: str) -> Live:
    ex = runner.executions.get(ident)
    if ex is None:
        raise ApiError(404, f"No execution {ident!r}.",
                       errors=[{"loc": ["path", "id"], "msg": "unknown execution"}],
                       kind="not-found")
    return ex


@router.get("", response_model=list[Execution], summary="Every execution, also of earlier runs")
async def list_executions(runner: ExecutionRunner = Depends(get_runner)) -> list[dict]:
    return [ex.view() for ex in runner.executions.values()]


@router.get("/{id}", response_model=Execution, summary="One execution")
async def get_execution(id: str = Path(), runner: ExecutionRunner = Depends(get_runner)) -> dict:
    return _find(runner, id).view()


@router.get("/{id}/events", summary="Live events (text/event-stream)",
            response_class=EventSourceResponse,
            responses={200: {"content": {"text/event-stream": {}},
                             "description": "execution_started, task_started, task_finished, "
                                            "execution_finished; from the first event on."}})
async def execution_events(id: str = Path(),
                           runner: ExecutionRunner = Depends(get_runner)) -> Any:
    ex = _find(runner, id)

    async def events():
        async for event in ex.stream():
            yield {"event": event["type"], "id": str(event["seq"]), "data": json.dumps(event)}

    return EventSourceResponse(events())


@router.post("/{id}/cancel", response_model=Execution, status_code=202,
             dependencies=[Depends(require_write_token)], summary="Cancel an execution")
async def cancel_execution(id: str = Path(),
                           runner: ExecutionRunner = Depends(get_runner)) -> dict:
    ex = _find(runner, id)
    if not runner.cancel(ex):
        raise ApiError(409, f"Execution {id!r} has already ended ({ex.status}).",
                       errors=[{"loc": ["path", "id"], "msg": f"status is {ex.status}"}],
                       kind="conflict")
    return ex.view()
