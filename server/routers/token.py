"""``GET /token``: whether the bearer token sent is the one writes need, without writing.

A client that keeps a token (the web page's token field, a script's configuration) can tell
a wrong one at once instead of at its first refused write."""
from __future__ import annotations

from fastapi import APIRouter, Depends, Response

from server.auth import require_write_token

router = APIRouter(tags=["service"])


@router.get("/token", status_code=204, response_class=Response, summary="Check a bearer token",
            dependencies=[Depends(require_write_token)],
            responses={401: {"description": "no bearer token sent"},
                       403: {"description": "not this service's token"}})
async def check_token() -> Response:
    return Response(status_code=204)
