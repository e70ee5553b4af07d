"""What both Cassia clients share (:mod:`clients.client`): configuration, the error type,
and the calls of every route of the service.

Each call is a :class:`_Call` (what to send, how to read the answer) that a client's ``_run``
sends, synchronously or not; :class:`_Base` defines every route once for both clients.
Responses are parsed into the service's own pydantic models (``server.schemas``).
"""
from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Generic, TypeVar
from urllib.parse import quote

import httpx
import rdflib
from pydantic import BaseModel, TypeAdapter

from clients.sparql_results import SPARQL_FORMATS, SparqlResult
from server.schemas import resources as r
from server.schemas.executions import Execution
from server.schemas.health import Health
from server.schemas.services import (Composition, Proposal, ServiceOffer, ServiceRequest,
                                     ServiceRequestCreate)
from server.schemas.state import State, StateEvent, StateEventCreate
from server.schemas.suitability import (AgentSummary, Building, PointSuitability, Slice,
                                        SuitabilityIndex)

DEFAULT_URL = "http://127.0.0.1:8000"
# The service sends a keep-alive comment every 15 s (sse-starlette's default ping): a stream
# silent for four of them is a dead one, not a quiet execution.
SSE_IDLE_TIMEOUT_S = 60.0
TOKEN_FILE = "api-token"  # the name server.auth writes; kept here so clients need no server
M = TypeVar("M", bound=BaseModel)


class CassiaError(Exception):
    """A failed call. ``status``, ``title``, ``detail``, ``errors`` (``[{"loc", "msg"}]``),
    ``type`` and ``instance`` come from the problem+json body; ``status`` is ``None`` when the
    service could not be reached."""

    def __init__(self, detail: str, *, status: int | None = None, title: str = "",
                 errors: list[dict[str, Any]] | None = None, type: str = "about:blank",
                 instance: str = "") -> None:
        super().__init__(f"{status} {title}: {detail}" if status else detail)
        self.status, self.title, self.detail = status, title, detail
        self.errors, self.type, self.instance = errors or [], type, instance

    @property
    def unreachable(self) -> bool:
        return self.status is None

    @classmethod
    def unexpected(cls, response: httpx.Response, why: str) -> CassiaError:
        """An answer that is not the service's (another server on that port, a proxy)."""
        request = response.request
        return cls(f"the answer to {request.method} {request.url.path} is not the Cassia "
                   f"service's: {why}", status=response.status_code,
                   title="Unexpected answer", instance=request.url.path)

    @classmethod
    def from_response(cls, response: httpx.Response) -> CassiaError:
        try:
            body = response.json()
        except ValueError:
            body = {}
        if not isinstance(body, dict):
            body = {}
        return cls(str(body.get("detail") or response.text[:200] or response.reason_phrase),
                   status=response.status_code,
                   title=str(body.get("title") or response.reason_phrase),
                   errors=list(body.get("errors") or []), type=str(body.get("type", "about:blank")),
                   instance=str(body.get("instance", response.request.url.path)))


@dataclass
class _Call:
    """One request and how to read its answer."""

    method: str
    path: str
    params: dict[str, Any] = field(default_factory=dict)
    json: Any = None
    content: str | None = None
    headers: dict[str, str] = field(default_factory=dict)
    read: Callable[[httpx.Response], Any] = lambda resp: resp.json()
    wait: float | None = None  # seconds the service may hold the answer back (``?wait=``)


def _model(model: Any) -> Callable[[httpx.Response], Any]:
    adapter = TypeAdapter(model)
    return lambda resp: adapter.validate_python(resp.json())


def _body(data: BaseModel | dict[str, Any], *, unset: bool) -> dict[str, Any]:
    if isinstance(data, BaseModel):
        return data.model_dump(mode="json", exclude_unset=unset, exclude_none=not unset)
    return dict(data)


def _or_building(read: Callable[[httpx.Response], Any]) -> Callable[[httpx.Response], Any]:
    """``read`` for a ready answer; a 202 (map set still building) reads as :class:`Building`."""
    building = _model(Building)
    return lambda resp: building(resp) if resp.status_code == 202 else read(resp)


def _no_body(resp: httpx.Response) -> None:
    return None


def _graph_param(graph: str | None) -> dict[str, str]:
    """The Graph Store Protocol's graph: ``?graph=IRI``, or ``?default`` for None."""
    return {"default": ""} if graph is None else {"graph": graph}


def _seg(ident: str) -> str:
    """An id as one path segment: ``a/b`` must not reach another route, and an empty one
    would name the collection instead."""
    if not str(ident):
        raise ValueError("an id must not be empty")
    return quote(str(ident), safe="")


def _check_url(url: str) -> str:
    """``url`` if it can address a service (``http(s)://host[:port]``), else ValueError."""
    try:
        parsed = httpx.URL(url)
    except (httpx.InvalidURL, TypeError, ValueError) as exc:
        raise ValueError(f"not a URL: {url!r} ({exc})") from None
    if parsed.scheme not in ("http", "https") or not parsed.host:
        raise ValueError(f"not an http:// or https:// URL with a host: {url!r}")
    return url


def _read(call: _Call, response: httpx.Response) -> Any:
    """``call.read`` of a 2xx answer; anything else, or a body ``read`` cannot take (HTML
    from another server, a JSON shape the model refuses), is a :class:`CassiaError`."""
    if not response.is_success:  # also a 3xx: the service never redirects a client route
        raise CassiaError.from_response(response)
    try:
        return call.read(response)
    except (ValueError, KeyError, TypeError, AttributeError) as exc:  # pydantic's too
        why = " ".join(str(exc).split())
        raise CassiaError.unexpected(response, f"{type(exc).__name__}: {why[:200]}") from None


def _stream_timeout(timeout: httpx.Timeout, idle: float | None) -> httpx.Timeout:
    """The client's timeouts, but ``idle`` seconds (None: no limit) between stream lines."""
    return httpx.Timeout(connect=timeout.connect, read=idle, write=timeout.write,
                         pool=timeout.pool)


class _Resource(Generic[M]):
    """A REST collection: ``list``, ``get``, ``create``, ``update`` (only the fields given),
    ``delete``. ``send`` is the owning client's ``_run`` (sync or async)."""

    def __init__(self, send: Callable[[_Call], Any], plural: str, model: type[M]) -> None:
        self._send, self._path, self._model = send, f"/{plural}", model

    def list(self) -> Any:
        return self._send(_Call("GET", self._path, read=_model(list[self._model])))

    def get(self, ident: str) -> Any:
        return self._send(_Call("GET", f"{self._path}/{_seg(ident)}", read=_model(self._model)))

    def create(self, data: BaseModel | dict[str, Any]) -> Any:
        return self._send(_Call("POST", self._path, json=_body(data, unset=False),
                                read=_model(self._model)))

    def update(self, ident: str, data: BaseModel | dict[str, Any]) -> Any:
        return self._send(_Call("PATCH", f"{self._path}/{_seg(ident)}",
                                json=_body(data, unset=True), read=_model(self._model)))

    def delete(self, ident: str) -> Any:
        return self._send(_Call("DELETE", f"{self._path}/{_seg(ident)}", read=_no_body))


def resolve_token(token: str | None = None, data_dir: str | Path | None = None) -> str | None:
    """The bearer token: ``token``, else ``CASSIA_API_TOKEN``, else the service's token file
    in ``data_dir`` (default ``CASSIA_DATA_DIR`` or ``./data``); ``None`` if none is found."""
    if token:
        return token
    if os.environ.get("CASSIA_API_TOKEN"):
        return os.environ["CASSIA_API_TOKEN"]
    path = Path(data_dir or os.environ.get("CASSIA_DATA_DIR") or "data") / TOKEN_FILE
    try:
        return path.read_text(encoding="utf-8").strip() or None
    except OSError:
        return None


class _Base:
    """What both clients share: configuration and the calls of every route."""

    def __init__(self, url: str | None, token: str | None, data_dir: str | Path | None) -> None:
        self.url = _check_url((url or os.environ.get("CASSIA_URL") or DEFAULT_URL).rstrip("/"))
        self.token = resolve_token(token, data_dir)
        self.headers = {"Accept": "application/json"}
        if self.token:
            self.headers["Authorization"] = f"Bearer {self.token}"
        send = self._run  # type: ignore[attr-defined]
        self.actors = _Resource(send, "actors", r.Actor)
        self.capabilities = _Resource(send, "capabilities", r.Capability)
        self.objects = _Resource(send, "objects", r.Object)
        self.surfaces = _Resource(send, "surfaces", r.Surface)
        self.devices = _Resource(send, "devices", r.Device)
        self.skills = _Resource(send, "skills", r.Skill)
        self.recipes = _Resource(send, "recipes", r.Recipe)

    # ---- the calls (each returns what ``_run`` gives back: a value, or an awaitable) ----
    def health(self) -> Any:
        return self._run(_Call("GET", "/health", read=_model(Health)))  # type: ignore

    def check_token(self) -> Any:
        """None when the client's token is the service's; else :class:`CassiaError` 401 (no
        token) or 403 (a wrong one). Writes nothing."""
        return self._run(_Call("GET", "/token", read=_no_body))  # type: ignore

    def capable_actors(self, capability: str, *, available_only: bool = True,
                       environment: str | None = None) -> Any:
        params = {"available_only": available_only, "environment": environment}
        return self._run(_Call("GET", f"/capabilities/{_seg(capability)}/actors",  # type: ignore
                               params=params, read=_model(list[str])))

    def state(self, at: datetime | str | None = None) -> Any:
        at = at.isoformat() if isinstance(at, datetime) else at
        return self._run(_Call("GET", "/state", params={"at": at},  # type: ignore
                               read=_model(State)))

    def events(self, entity: str | None = None, kind: str | None = None) -> Any:
        return self._run(_Call("GET", "/state/events",  # type: ignore
                               params={"entity": entity, "kind": kind},
                               read=_model(list[StateEvent])))

    def record_event(self, event: StateEventCreate | dict[str, Any]) -> Any:
        return self._run(_Call("POST", "/state/events",  # type: ignore
                               json=_body(event, unset=False), read=_model(StateEvent)))

    def set_available(self, actor: str, available: bool) -> Any:
        """Take ``actor`` offline (``False``) or bring it back: an availability event."""
        return self.record_event(StateEventCreate(entity=actor, kind="availability",
                                                  value=available))

    def offers(self, environment: str | None = None) -> Any:
        return self._run(_Call("GET", "/services/offers",  # type: ignore
                               params={"environment": environment},
                               read=_model(list[ServiceOffer])))

    def request_service(self, service: str,
                        options: ServiceRequestCreate | dict[str, Any] | None = None) -> Any:
        """``POST /services/{service}/requests``: the service composes the recipe's problem
        from the knowledge base, plans it and starts executing it; answers the
        :class:`ServiceRequest` (``.execution`` is the execution's id)."""
        return self._run(_Call("POST", f"/services/{_seg(service)}/requests",  # type: ignore
                               json=_body(options or {}, unset=False),
                               read=_model(ServiceRequest)))

    def service_request(self, request_id: str) -> Any:
        return self._run(_Call("GET", f"/requests/{_seg(request_id)}",  # type: ignore
                               read=_model(ServiceRequest)))

    def composition(self, service: str) -> Any:
        """The skills composing ``service``: per task, every capable actor ranked by its
        competence factor under the current context, and why."""
        return self._run(_Call("GET", f"/services/{_seg(service)}/composition",  # type: ignore
                               read=_model(Composition)))

    def proposals(self) -> Any:
        """Proactive offers raised by the context rules now."""
        return self._run(_Call("GET", "/services/proposals",  # type: ignore
                               read=_model(list[Proposal])))

    def accept_proposal(self, proposal: str) -> Any:
        """Accept a proactive offer: requests its service; answers the ServiceRequest."""
        path = f"/services/proposals/{_seg(proposal)}/accept"
        return self._run(_Call("POST", path, read=_model(ServiceRequest)))  # type: ignore

    def decline_proposal(self, proposal: str) -> Any:
        path = f"/services/proposals/{_seg(proposal)}/decline"
        return self._run(_Call("POST", path, read=_model(Proposal)))  # type: ignore

    def executions(self) -> Any:
        return self._run(_Call("GET", "/executions",  # type: ignore
                               read=_model(list[Execution])))

    def execution(self, execution_id: str) -> Any:
        return self._run(_Call("GET", f"/executions/{_seg(execution_id)}",  # type: ignore
                               read=_model(Execution)))

    def cancel_execution(self, execution_id: str) -> Any:
        return self._run(_Call("POST", f"/executions/{_seg(execution_id)}/cancel",  # type: ignore
                               read=_model(Execution)))

    def plan(self, problem: dict[str, Any], *, method: str | None = None,
             bid_rule: str | None = None, time_limit_s: float | None = None) -> Any:
        """``POST /plans``: the planner alone; answers the schedule dict."""
        params = {"method": method, "bid_rule": bid_rule, "time_limit_s": time_limit_s}
        return self._run(_Call("POST", "/plans", params=params, json=problem))  # type: ignore

    def plan_schema(self) -> Any:
        """The JSON Schema of the planner's problem."""
        return self._run(_Call("GET", "/plans/schema"))  # type: ignore

    def sparql(self, query: str) -> Any:
        """A SELECT or ASK query; answers a :class:`SparqlResult`."""
        return self._run(_Call(  # type: ignore
            "POST", "/sparql", content=query,
            headers={"Content-Type": "application/sparql-query",
                     "Accept": SPARQL_FORMATS["json"]},
            read=lambda resp: SparqlResult.from_json(resp.json())))

    def sparql_text(self, query: str, format: str = "json") -> Any:
        """Any query, answered as text in ``format`` (a key of :data:`SPARQL_FORMATS`)."""
        if format not in SPARQL_FORMATS:
            raise ValueError(f"format must be one of {', '.join(SPARQL_FORMATS)}, not {format!r}")
        return self._run(_Call(  # type: ignore
            "POST", "/sparql", content=query,
            headers={"Content-Type": "application/sparql-query",
                     "Accept": SPARQL_FORMATS[format]},
            read=lambda resp: resp.text))

    def sparql_update(self, update: str) -> Any:
        return self._run(_Call(  # type: ignore
            "POST", "/sparql", content=update,
            headers={"Content-Type": "application/sparql-update"}, read=_no_body))

    def graph(self, graph: str | None = None) -> Any:
        """``GET /graph-store``: one of the store's graphs (its IRI), or with None the default
        graph (the union of all), as an ``rdflib.Graph``."""
        return self._run(_Call(  # type: ignore
            "GET", "/graph-store", params=_graph_param(graph),
            headers={"Accept": "application/n-triples"},
            read=lambda resp: rdflib.Graph().parse(data=resp.text, format="nt")))

    def put_graph(self, graph: str, triples: Any, *, replace: bool = True) -> Any:
        """Replace (``replace``, ``PUT``) or add to (``POST``) the graph ``graph`` with
        ``triples`` (an ``rdflib.Graph`` or any iterable of rdflib triples), in one
        transaction. ``graph=None`` adds to the default graph's instances (no replace)."""
        body = rdflib.Graph()
        for triple in triples:
            body.add(triple)
        return self._run(_Call(  # type: ignore
            "PUT" if replace else "POST", "/graph-store", params=_graph_param(graph),
            content=body.serialize(format="nt"),
            headers={"Content-Type": "application/n-triples"}, read=_no_body))

    def delete_graph(self, graph: str) -> Any:
        """Empty the graph ``graph``."""
        return self._run(_Call("DELETE", "/graph-store",  # type: ignore
                               params=_graph_param(graph), read=_no_body))

    def suitability(self, resolution: float | None = None) -> Any:
        """``GET /suitability``: agents, objects, the grid at ``resolution`` and the map sets
        built or building (:class:`SuitabilityIndex`)."""
        return self._run(_Call("GET", "/suitability",  # type: ignore
                               params={"resolution": resolution}, read=_model(SuitabilityIndex)))

    def suitability_summary(self, agent: str, object: str | None = None,
                            resolution: float | None = None, wait: float | None = None) -> Any:
        """One agent's map summary (:class:`AgentSummary`), or :class:`Building` (202) while
        the map set is built; ``wait`` seconds (≤ 60) lets the service wait for it."""
        params = {"object": object, "resolution": resolution, "wait": wait}
        return self._run(_Call("GET", f"/suitability/{_seg(agent)}", params=params,  # type: ignore
                               read=_or_building(_model(AgentSummary)), wait=wait))

    def suitability_slice(self, agent: str, z: float, object: str | None = None,
                          resolution: float | None = None, format: str = "png",
                          wait: float | None = None) -> Any:
        """A horizontal slice at height ``z``: PNG bytes (``format="png"``) or a
        :class:`Slice` (``"json"``); :class:`Building` while the map set is built."""
        params = {"z": z, "object": object, "resolution": resolution, "format": format,
                  "wait": wait}
        read = (lambda resp: resp.content) if format == "png" else _model(Slice)
        return self._run(_Call("GET", f"/suitability/{_seg(agent)}/slice",  # type: ignore
                               params=params, read=_or_building(read), wait=wait))

    def suitability_point(self, x: float, y: float, z: float, object: str | None = None,
                          resolution: float | None = None, wait: float | None = None) -> Any:
        """Φ and p1..p6 of every agent at a point (:class:`PointSuitability`), or
        :class:`Building`."""
        params = {"x": x, "y": y, "z": z, "object": object, "resolution": resolution,
                  "wait": wait}
        return self._run(_Call("GET", "/suitability/point", params=params,  # type: ignore
                               read=_or_building(_model(PointSuitability)), wait=wait))

    # ---- shared by both ``_run`` ----
    def _request(self, call: _Call) -> dict[str, Any]:
        params = {k: v for k, v in call.params.items() if v is not None}
        request = {"method": call.method, "url": call.path, "params": params, "json": call.json,
                   "content": call.content, "headers": call.headers}
        timeout: httpx.Timeout = self._http.timeout  # type: ignore[attr-defined]
        if isinstance(call.wait, (int, float)) and call.wait > 0 and timeout.read is not None:
            # The service holds the answer back up to ``wait`` s: read that much longer.
            request["timeout"] = httpx.Timeout(connect=timeout.connect, write=timeout.write,
                                               pool=timeout.pool, read=timeout.read + call.wait)
        return request

    def _unreachable(self, exc: httpx.TransportError) -> CassiaError:
        what = "timed out" if isinstance(exc, httpx.TimeoutException) else "is unreachable"
        return CassiaError(f"the Cassia service at {self.url} {what} ({exc})")
