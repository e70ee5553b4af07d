"""A pure ASGI middleware that refuses request bodies over a size limit with 413.

It checks ``Content-Length`` before the app runs, and counts the bytes of bodies sent without
one (chunked), so a client cannot stream an unbounded body into memory.
"""
from __future__ import annotations

from typing import Any

from starlette.requests import Request
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.errors import ApiError, problem_response


def _too_large(limit: int) -> ApiError:
    return ApiError(413, f"The request body is larger than the {limit}-byte limit.",
                    errors=[{"loc": ["body"], "msg": f"more than {limit} bytes"}],
                    kind="body-too-large")


class BodyLimit:
    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > self.max_bytes):
            error = _too_large(self.max_bytes)
            if not length.isdigit():
                error = ApiError(400, "Content-Length is not a number.",
                                 errors=[{"loc": ["header", "Content-Length"], "msg": "not a number"}])
            response = problem_response(Request(scope), error.status, error.detail,
                                        errors=error.errors, kind=error.kind)
            await response(scope, receive, send)
            return
        seen = 0

        async def counting_receive() -> Message:
            nonlocal seen
            message: dict[str, Any] = dict(await receive())
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    # Raised inside the route while it reads the body; the app's ApiError
                    # handler answers it.
                    raise _too_large(self.max_bytes)
            return message

        await self.app(scope, counting_receive, send)


class HeadAsGet:
    """HEAD answered as GET without the body (RFC 9110 §9.3.2: a server that serves GET
    serves HEAD). FastAPI routes declared with GET do not match HEAD, so ``HEAD /health`` or
    ``HEAD /sparql?query=...`` was a 405. The app runs with a copy of the scope saying GET;
    the status and headers (Content-Type, Content-Length) go out unchanged, the body never."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] != "HEAD":
            await self.app(scope, receive, send)
            return
        finished = False

        async def bodiless_send(message: Message) -> None:
            nonlocal finished
            if message["type"] == "http.response.start":
                await send(message)
            elif message["type"] == "http.response.body" and not finished:
                finished = True  # a stream's later parts are dropped; it ends at disconnect
                await send({"type": "http.response.body", "body": b"", "more_body": False})

        await self.app({**scope, "method": "GET"}, receive, bodiless_send)
