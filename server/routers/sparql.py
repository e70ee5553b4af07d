"""``/sparql``: the SPARQL 1.1 Protocol endpoint over the knowledge base.

Queries are open and answered in the format negotiated from ``Accept``; updates need the
bearer token. Every call to the knowledge base runs in a worker thread; a query that runs past
``sparql_timeout_s`` is answered 503 and its thread abandoned, so a heavy query can stall
neither the event loop nor, thanks to a separate thread limiter, other requests' threads.
Queries run one at a time (one worker thread, :data:`server.app.SPARQL_THREADS`; REST reads run
beside them), and the time
limit counts from the request's start: a query still waiting when its time is up never runs.
A query first waits for the inferred graph to be rebuilt over the writes acknowledged before it
(read-your-writes; :meth:`ontology.KnowledgeBase.wait_fresh`), outside its time limit: that
wait is the reasoner's work, not the query's.
"""
from __future__ import annotations

import codecs
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any
from urllib.parse import parse_qsl

import anyio
import anyio.to_thread
from fastapi import APIRouter, Depends, Request, Response

from ontology import GRAPHS
from server import sparql
from server.auth import check_write_token
from server.deps import get_kb, get_settings
from server.errors import ApiError
from server.knowledge import (KnowledgeError, QueryTimeout, SparqlSyntaxError, UpdateTooLarge,
                              run_blocking)
from server.negotiation import choose
from server.settings import Settings

router = APIRouter(tags=["sparql"])

# Extra seconds the service waits past the knowledge base's own limit before abandoning.
GRACE_S = 1.0

_PARAMS_DOC: list[dict[str, Any]] = [
    {"name": "query", "in": "query", "schema": {"type": "string"},
     "description": "The SPARQL query (GET, or POST with application/sparql-query: omit)."},
    {"name": "default-graph-uri", "in": "query",
     "schema": {"type": "array", "items": {"type": "string"}}},
    {"name": "named-graph-uri", "in": "query",
     "schema": {"type": "array", "items": {"type": "string"}}},
]
_RESPONSES_DOC: dict[int | str, dict[str, Any]] = {
    200: {"description": "Results, in the format negotiated from Accept; a GET without "
                 "parameters: the SPARQL 1.1 Service Description (an RDF graph).",
          "content": {o.accept: {} for o in sparql.ALL_OFFERS}},
    204: {"description": "The update was applied."},
    400: {"description": "Malformed request or SPARQL syntax error."},
    401: {"description": "An update without a bearer token."},
    403: {"description": "An update with a wrong bearer token."},
    406: {"description": "No acceptable result format."},
    413: {"description": "The query or update is longer than sparql_max_chars (an update of "
                 "only INSERT DATA / DELETE DATA: sparql_data_max_chars), or the body is "
                 "larger than max_body_bytes."},
    415: {"description": "Unsupported request Content-Type."},
    503: {"description": "The query ran past the time limit."},
}


def _multi(items: Any) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for key, value in items:
        out.setdefault(key, []).append(value if isinstance(value, str) else "")
    return out


def _charset(content_type: str | None) -> str:
    for param in (content_type or "").split(";")[1:]:
        key, _, value = param.partition("=")
        if key.strip().lower() == "charset":
            return value.strip().strip('"') or "utf-8"
    return "utf-8"


def _require_utf8(media: str, charset: str) -> None:
    """SPARQL 1.1 Protocol §2.1.3: for a query or update POSTed directly "UTF-8 is the only
    valid charset" (W3C tests bad_query_non_utf8 / bad_update_non_utf8: 4xx). A UTF-16 body
    used to be decoded and run."""
    try:
        name = codecs.lookup(charset).name
    except LookupError:
        name = charset
    if name != "utf-8":
        raise ApiError(415, f"The body of an {media} POST must be UTF-8, not {charset!r}.",
                       errors=[{"loc": ["header", "Content-Type"],
                                "msg": "charset must be UTF-8"}],
                       kind="unsupported-media-type")


def _decode_error(what: str, charset: str, exc: Exception, loc: list[str]) -> ApiError:
    return ApiError(400, f"The {what} is not valid {charset}: {exc}",
                    errors=[{"loc": loc, "msg": str(exc)}], kind="malformed-body")


def _parse_urlencoded(raw: bytes, charset: str, what: str,
                      loc: list[str]) -> dict[str, list[str]]:
    """Percent-decoded parameters; bytes that are not ``charset`` are a 400, never silently
    replaced by U+FFFD (Starlette's form parser does that: a literal "café" sent as Latin-1
    was stored as "caf" + U+FFFD)."""
    try:  # unencoded bytes (curl --data 'query=... "café"') are in the charset too
        pairs = parse_qsl(raw.decode(charset), keep_blank_values=True, encoding=charset,
                          errors="strict")
    except (LookupError, UnicodeDecodeError) as exc:
        raise _decode_error(what, charset, exc, loc) from None
    return _multi(pairs)


async def _read_operation(request: Request) -> sparql.Operation:
    content_type = request.headers.get("content-type")
    media = (content_type or "").split(";")[0].strip().lower()
    form = body = None
    if request.method == "POST" and media == sparql.FORM:
        form = _parse_urlencoded(await request.body(), _charset(content_type), "body", ["body"])
    elif request.method == "POST" and media in (sparql.SPARQL_QUERY, sparql.SPARQL_UPDATE):
        charset = _charset(content_type)
        _require_utf8(media, charset)
        raw = await request.body()
        try:
            body = raw.decode(charset)
        except (LookupError, UnicodeDecodeError) as exc:
            raise _decode_error("body", charset, exc, ["body"]) from None
    url_params = _parse_urlencoded(request.scope.get("query_string", b""), "utf-8",
                                   "query string", ["query"])
    return sparql.parse_operation(request.method, content_type, url_params, form, body)


def _syntax_error(op: sparql.Operation, exc: Exception) -> ApiError:
    detail = sparql.misplaced_operation(op.kind, op.text) or f"SPARQL syntax error: {exc}"
    return ApiError(400, detail, errors=[{"loc": [op.kind], "msg": str(exc)}],
                    kind="sparql-syntax")


def _knowledge_error(op: sparql.Operation, exc: KnowledgeError) -> ApiError:
    term = getattr(exc, "term", None)
    loc = [op.kind, term] if term else [op.kind]
    return ApiError(400, str(exc), errors=[{"loc": loc, "msg": str(exc)}], kind="knowledge")


def _timeout(settings: Settings) -> ApiError:
    return ApiError(503, f"The query ran past the {settings.sparql_timeout_s:g} s time limit; "
                    "narrow it (LIMIT, more specific patterns) and retry.",
                    errors=[{"loc": ["query"], "msg": "time limit exceeded"}],
                    kind="query-timeout", headers={"Retry-After": "1"})


async def _answer_query(request: Request, op: sparql.Operation, kb: Any,
                        settings: Settings) -> Response:
    accept = request.headers.get("accept")
    if choose(accept, sparql.ALL_OFFERS) is None:  # refuse before doing any work
        raise _not_acceptable(accept)

    def work() -> tuple[bytes, str] | str:
        # The time limit counts from the request's start, waiting for the query thread
        # included: a query that waited out its time never runs, and one abandoned at
        # fail_after below has already stopped (its own limit ends GRACE_S earlier).
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise QueryTimeout("the time limit passed before the query could start")
        result = kb.query(op.text, default_graph_uris=op.uris("default-graph-uri"),
                          named_graph_uris=op.uris("named-graph-uri"),
                          timeout_s=remaining, await_inference=False)
        offer = choose(accept, sparql.offers_for(result.type))
        if offer is None:
            return result.type  # acceptable for another kind of query, not this one
        # Serializing evaluates rdflib's lazy results: it belongs under the same time limit.
        try:
            return sparql.serialize_result(result, offer), offer.content_type
        except UnicodeEncodeError as exc:  # "\uD800" in the query's text: it was a 500
            raise ApiError(400, f"A value in the results is not valid Unicode and cannot be "
                           f"written as UTF-8: {exc.reason} at {exc.object[exc.start:exc.end]!r}.",
                           errors=[{"loc": ["query", "query"], "msg": "a lone surrogate"}],
                           kind="knowledge") from None

    # Every write acknowledged before this request is reasoned over once this returns (or
    # the run failed, or took longer than reasoning_wait_s: then the last inferred graph).
    # The time limit starts now, unless a reasoning run is pending: waiting for it is the
    # reasoner's work. Otherwise wait_fresh waits only for the knowledge base's lock, which
    # a running query holds; that wait counts, or queries queued behind one another ran
    # their whole limits one after another.
    status = getattr(kb, "inference_status", None)
    reasoning = bool(status is not None and status().get("pending"))
    started = time.monotonic()
    await run_blocking(kb.wait_fresh)
    deadline = (time.monotonic() if reasoning else started) + settings.sparql_timeout_s
    try:
        with _knowledge_errors(op, settings), \
                anyio.fail_after(max(deadline - time.monotonic(), 0) + GRACE_S):
            answer = await anyio.to_thread.run_sync(
                work, abandon_on_cancel=True, limiter=request.app.state.sparql_limiter)
    except TimeoutError:
        raise _timeout(settings) from None
    if isinstance(answer, str):  # name only the formats of this query's kind
        kind = f"{'an' if answer == 'ASK' else 'a'} {answer} query"
        raise sparql.not_acceptable(accept, sparql.offers_for(answer), kind)
    content, content_type = answer
    return Response(content, media_type=content_type, headers={"Vary": "Accept"})


def _describe_service(request: Request) -> Response:
    accept = request.headers.get("accept")
    offer = choose(accept, sparql.GRAPH_OFFERS)
    if offer is None:
        raise sparql.not_acceptable(accept, sparql.GRAPH_OFFERS, "the service description")
    endpoint = str(request.url.replace(query=None, fragment=None))
    graph = sparql.service_description(endpoint, GRAPHS)
    return Response(graph.serialize(format=offer.format, encoding="utf-8"),
                    media_type=offer.content_type, headers={"Vary": "Accept"})


def _not_acceptable(accept: str | None) -> ApiError:
    return sparql.not_acceptable(accept, sparql.ALL_OFFERS, "this query")


async def _apply_update(request: Request, op: sparql.Operation, kb: Any,
                        settings: Settings) -> Response:
    check_write_token(request)
    kwargs: dict[str, Any] = {"timeout_s": settings.sparql_timeout_s}
    if len(op.text) > settings.sparql_max_chars:  # fine for INSERT DATA / DELETE DATA only
        kwargs["slow_max_chars"] = settings.sparql_max_chars
    if op.graphs:
        if sparql.declares_dataset(op.text):
            raise ApiError(400, "The update has its own USING/USING NAMED/WITH; it cannot also "
                           "take using-graph-uri / using-named-graph-uri.",
                           errors=[{"loc": ["query", next(iter(op.graphs))],
                                    "msg": "conflicts with the update's dataset clauses"}],
                           kind="sparql-protocol")
        kwargs.update(using_graph_uris=op.uris("using-graph-uri"),
                      using_named_graph_uris=op.uris("using-named-graph-uri"))
    with _knowledge_errors(op, settings):
        # No abandoning here: an update is awaited to its end, so its answer tells the truth
        # about what the store now holds (the knowledge base enforces timeout_s itself).
        await anyio.to_thread.run_sync(lambda: kb.update(op.text, **kwargs))
    return Response(status_code=204)


@contextmanager
def _knowledge_errors(op: sparql.Operation, settings: Settings) -> Iterator[None]:
    """The knowledge base's refusals as protocol answers: 503 past the time limit, 400 for a
    syntax error (the parser's message) or a term it refuses."""
    try:
        yield
    except QueryTimeout:
        raise _timeout(settings) from None
    except UpdateTooLarge:
        raise _too_large(op, settings.sparql_max_chars, "CASSIA_SPARQL_MAX_CHARS",
                         " unless it is only INSERT DATA / DELETE DATA") from None
    except SparqlSyntaxError as exc:
        raise _syntax_error(op, exc) from None
    except KnowledgeError as exc:
        raise _knowledge_error(op, exc) from None


def _too_large(op: sparql.Operation, limit: int, env: str, unless: str = "") -> ApiError:
    return ApiError(413, f"The {op.kind} has {len(op.text)} characters; at most "
                    f"{limit} are parsed{unless} ({env}).",
                    errors=[{"loc": [op.kind], "msg": "too long"}], kind="too-large")


async def sparql_endpoint(request: Request, kb: Any = Depends(get_kb),
                          settings: Settings = Depends(get_settings)) -> Response:
    """Query (GET ``?query=``, POST form ``query=``, POST application/sparql-query) or update
    (POST form ``update=``, POST application/sparql-update; bearer token needed). A GET
    without any parameter answers the service description."""
    if request.method == "GET" and not request.query_params:
        return _describe_service(request)
    op = await _read_operation(request)
    data_max = max(settings.sparql_data_max_chars, settings.sparql_max_chars)
    if op.kind == "update" and len(op.text) > data_max:
        raise _too_large(op, data_max, "CASSIA_SPARQL_DATA_MAX_CHARS")
    if op.kind == "query" and len(op.text) > settings.sparql_max_chars:
        raise _too_large(op, settings.sparql_max_chars, "CASSIA_SPARQL_MAX_CHARS")
    # A longer update is parsed only if it is INSERT DATA / DELETE DATA (a fast, linear
    # parser); anything else over sparql_max_chars is refused by kb.update (UpdateTooLarge).
    if op.kind == "update":
        return await _apply_update(request, op, kb, settings)
    return await _answer_query(request, op, kb, settings)


_BODY_DOC: dict[str, Any] = {"required": True, "content": {
    sparql.FORM: {"schema": {"type": "object", "properties": {
        "query": {"type": "string"}, "update": {"type": "string"},
        "default-graph-uri": {"type": "array", "items": {"type": "string"}},
        "named-graph-uri": {"type": "array", "items": {"type": "string"}}}}},
    sparql.SPARQL_QUERY: {"schema": {"type": "string"}},
    sparql.SPARQL_UPDATE: {"schema": {"type": "string"}},
}}

for _method in ("GET", "POST"):
    _extra: dict[str, Any] = {"parameters": _PARAMS_DOC}
    if _method == "POST":
        _extra["requestBody"] = _BODY_DOC
    router.add_api_route("/sparql", sparql_endpoint, methods=[_method],
                         operation_id=f"sparql_{_method.lower()}",
                         summary=f"SPARQL 1.1 Protocol ({_method})", responses=_RESPONSES_DOC,
                         openapi_extra=_extra)
