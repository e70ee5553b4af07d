"""Errors as ``application/problem+json`` (RFC 9457).

Every error the service answers has ``type``, ``title``, ``status``, ``detail``, ``instance``
and ``errors: [{"loc": [...], "msg": ...}]`` naming the offending field and the reason.
Route code raises :class:`ApiError`; the handlers installed by :func:`install_handlers` turn it,
FastAPI's validation errors, Starlette's HTTP errors and any unexpected exception (500, without
its traceback) into that shape.
"""
from __future__ import annotations

import logging
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from ontology import KnowledgeError

PROBLEM_JSON = "application/problem+json"
log = logging.getLogger("server.errors")


class ApiError(Exception):
    """An error answered to the client as problem+json.

    ``errors`` is a list of ``{"loc": [...], "msg": str}``; ``kind`` becomes the problem
    ``type`` (``/problems/<kind>``), ``about:blank`` when omitted.
    """

    def __init__(self, status: int, detail: str, *, errors: list[dict[str, Any]] | None = None,
                 kind: str | None = None, headers: dict[str, str] | None = None) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.errors = errors or []
        self.kind = kind
        self.headers = headers or {}


def problem_response(request: Request, status: int, detail: str, *,
                     errors: list[dict[str, Any]] | None = None, kind: str | None = None,
                     headers: dict[str, str] | None = None) -> JSONResponse:
    """Build the RFC 9457 response for ``request``."""
    body = {
        "type": f"/problems/{kind}" if kind else "about:blank",
        "title": HTTPStatus(status).phrase,
        "status": status,
        "detail": detail,
        "instance": request.url.path,
        "errors": [{"loc": list(e.get("loc", [])), "msg": str(e.get("msg", ""))}
                   for e in (errors or [])],
    }
    return JSONResponse(body, status_code=status, media_type=PROBLEM_JSON, headers=headers)


async def _api_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ApiError)
    return problem_response(request, exc.status, exc.detail, errors=exc.errors, kind=exc.kind,
                            headers=exc.headers)


def _is_json(content_type: str) -> bool:
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or media.endswith("+json")


async def _validation_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [{"loc": list(e.get("loc", ())), "msg": e.get("msg", "")} for e in exc.errors()]
    # FastAPI reads a body of another media type as bytes, which then "is not an object":
    # the real fault is the Content-Type (415), not the fields.
    content_type = request.headers.get("content-type")
    if content_type and not _is_json(content_type) and any(
            e["loc"] == ["body"] for e in errors):
        return problem_response(request, 415, f"The body must be application/json, not "
                                f"{content_type}.", kind="unsupported-media-type",
                                errors=[{"loc": ["header", "Content-Type"],
                                         "msg": "must be application/json"}])
    # A body that is not JSON at all is a malformed request (400), not an invalid value (422).
    if exc.errors() and all(e.get("type") == "json_invalid" for e in exc.errors()):
        return problem_response(request, 400, "The request body is not valid JSON.",
                                errors=errors, kind="malformed-body")
    return problem_response(request, 422, "The request has invalid fields.", errors=errors,
                            kind="validation")


_METHODS = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS")


def _allowed_methods(request: Request) -> str:
    """Every method some route serves at this path. Starlette's 405 names only the first
    partly matching route's methods (``GET`` for ``/actors``, which also takes ``POST``);
    RFC 9110 §15.5.6 wants them all. Each method is probed as a fresh request for the path:
    FastAPI nests included routers (no ``methods`` on the app's own routes), and those match
    fully only for a method they serve."""
    methods: set[str] = set()
    for method in _METHODS:
        probe = {"type": "http", "method": method, "path": request.scope["path"],
                 "root_path": request.scope.get("root_path", ""), "path_params": {}}
        if any(route.matches(probe)[0] == Match.FULL for route in request.app.router.routes):
            methods.add(method)
    if "GET" in methods:
        methods.add("HEAD")  # server.limits.HeadAsGet answers it
    return ", ".join(sorted(methods))


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    detail = exc.detail if isinstance(exc.detail, str) else HTTPStatus(exc.status_code).phrase
    headers = dict(exc.headers or {})
    if exc.status_code == 400 and isinstance(exc.__cause__, ValueError):
        # FastAPI's "error parsing the body": a body that is not UTF-8 (UnicodeDecodeError).
        return problem_response(request, 400, "The request body is not valid UTF-8 JSON.",
                                errors=[{"loc": ["body"], "msg": str(exc.__cause__)[:200]}],
                                kind="malformed-body")
    if exc.status_code == 405 and (allowed := _allowed_methods(request)):
        headers["Allow"] = allowed
    return problem_response(request, exc.status_code, detail, headers=headers)


async def _knowledge_error(request: Request, exc: Exception) -> JSONResponse:
    # The knowledge base raises KnowledgeError only for bad input (ontology.errors); a route
    # that did not map it to its own field still answers 422 naming the term, never 500.
    assert isinstance(exc, KnowledgeError)
    loc = [exc.term] if exc.term else []
    return problem_response(request, 422, str(exc), errors=[{"loc": loc, "msg": str(exc)}],
                            kind="validation")


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    # The traceback goes to the server log only; the client learns nothing of the internals.
    log.error("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    return problem_response(request, 500, "The service failed to handle the request.",
                            kind="internal")


def install_handlers(app: FastAPI) -> None:
    """Make every error of ``app`` a problem+json response."""
    app.add_exception_handler(ApiError, _api_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(KnowledgeError, _knowledge_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(Exception, _unexpected)
