"""The app's foundation in-process: health, OpenAPI, problem+json errors, auth and the token
file, the body limit, and the lifespan's startables."""
from __future__ import annotations

import logging
import os
import stat

import httpx
import pytest
from pydantic import BaseModel, Field

from server.app import create_app
from server.auth import RedactToken
from server.settings import Settings
from test_server_support import (AUTH, EX, TOKEN, _client, anyio_backend, app, client,  # noqa: F401
                                 make_settings, open_unseeded, seeded_settings,
                                 seeded_template)

pytestmark = pytest.mark.anyio
PROBLEM_KEYS = {"type", "title", "status", "detail", "instance", "errors"}


async def test_health_reports_the_reasoner(client, app):
    r = await client.get("/health")
    assert r.status_code == 200
    assert r.json()["status"] == "ok"
    assert r.json()["reasoner"] == app.state.kb.reasoner_used


async def test_openapi_31_and_docs(client):
    spec = (await client.get("/openapi.json")).json()
    assert spec["openapi"].startswith("3.1")
    assert {"get", "post"} <= set(spec["paths"]["/sparql"])
    assert "post" in spec["paths"]["/plans"] and "get" in spec["paths"]["/plans/schema"]
    r = await client.get("/docs")
    assert r.status_code == 200 and "swagger" in r.text.lower()


async def test_unknown_route_is_problem_json(client):
    r = await client.get("/no/such/thing")
    assert r.status_code == 404
    assert r.headers["content-type"] == "application/problem+json"
    body = r.json()
    assert set(body) == PROBLEM_KEYS
    assert body["status"] == 404 and body["instance"] == "/no/such/thing"


async def test_405_allow_names_every_method_of_the_path(client):
    """FastAPI nests included routers: the Allow header must still list every method the path
    serves (it answered just "GET" for /sparql and /actors, which also take POST)."""
    for path, allowed in (("/sparql", "GET, HEAD, POST"), ("/actors", "GET, HEAD, POST"),
                          ("/actors/M1", "DELETE, GET, HEAD, PATCH")):
        r = await client.put(path, content=b"x")
        assert r.status_code == 405, (path, r.text)
        assert r.headers["allow"] == allowed, path
        assert r.headers["content-type"] == "application/problem+json"


async def test_head_is_get_without_the_body(client):
    """RFC 9110 §9.3.2: HEAD /health, HEAD /sparql?query= were 405 (FastAPI GET routes do not
    take HEAD); monitoring probes and link checkers send HEAD."""
    for path, params in (("/health", {}), ("/actors", {}),
                         ("/sparql", {"query": "ASK { ?s ?p ?o }"})):
        get = await client.get(path, params=params)
        head = await client.head(path, params=params)
        assert head.status_code == get.status_code == 200, (path, head.text)
        assert head.content == b""
        assert head.headers["content-type"] == get.headers["content-type"]
        assert head.headers["content-length"] == str(len(get.content))
    r = await client.head("/sparql")  # no query: the same problem as GET, without the body
    assert r.status_code == (await client.get("/sparql")).status_code and r.content == b""


class Thing(BaseModel):
    name: str = Field(min_length=1)
    mass_kg: float = Field(gt=0)


async def test_validation_error_names_the_field(tmp_path):
    app = create_app(make_settings(tmp_path), open_kb=open_unseeded)

    @app.post("/things")
    async def make_thing(thing: Thing) -> Thing:
        return thing

    async for c in _client(app):
        r = await c.post("/things", json={"name": "cup", "mass_kg": -1})
        assert r.status_code == 422
        assert r.headers["content-type"] == "application/problem+json"
        assert [e["loc"] for e in r.json()["errors"]] == [["body", "mass_kg"]]
        r = await c.post("/things", content=b"{not json", headers={"Content-Type": "application/json"})
        assert r.status_code == 400 and r.json()["errors"]


async def test_unexpected_error_is_500_without_internals(tmp_path):
    app = create_app(make_settings(tmp_path), open_kb=open_unseeded)

    @app.get("/boom")
    async def boom() -> None:
        raise RuntimeError("secret internal detail /etc/passwd")

    async for c in _client(app):
        r = await c.get("/boom")
    assert r.status_code == 500
    assert r.headers["content-type"] == "application/problem+json"
    assert "secret internal detail" not in r.text and "Traceback" not in r.text
    assert set(r.json()) == PROBLEM_KEYS


async def test_body_over_the_limit_is_413_and_changes_nothing(tmp_path):
    app = create_app(make_settings(tmp_path, max_body_bytes=200), open_kb=open_unseeded)
    big = f'INSERT DATA {{ <{EX}big> <{EX}p> "{"x" * 300}" }}'
    async for c in _client(app):
        headers = {**AUTH, "Content-Type": "application/sparql-update"}
        r = await c.post("/sparql", content=big, headers=headers)
        assert r.status_code == 413
        assert r.headers["content-type"] == "application/problem+json"

        async def chunks():  # no Content-Length: the limit counts the bytes
            for i in range(0, len(big), 50):
                yield big[i:i + 50].encode()

        r = await c.post("/sparql", content=chunks(), headers=headers)
        assert r.status_code == 413
        r = await c.get("/sparql", params={"query": f"ASK {{ <{EX}big> ?p ?o }}"})
        assert r.json()["boolean"] is False


async def test_generated_token_file_is_private_and_guards_writes(tmp_path):
    settings = Settings(data_dir=tmp_path / "data", device_adapters="")  # no CASSIA_API_TOKEN
    assert settings.api_token is None
    app = create_app(settings, open_kb=open_unseeded)
    update = {"update": f'INSERT DATA {{ <{EX}t> <{EX}p> "1" }}'}
    async for c in _client(app):
        path = tmp_path / "data" / "api-token"
        assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
        token = path.read_text().strip()
        assert len(token) >= 32
        assert (await c.post("/sparql", data=update)).status_code == 401
        assert (await c.post("/sparql", data=update, headers=AUTH)).status_code == 403
        r = await c.post("/sparql", data=update, headers={"Authorization": f"Bearer {token}"})
        assert r.status_code == 204
    # A second start keeps the same token.
    app = create_app(Settings(data_dir=tmp_path / "data", device_adapters=""), open_kb=open_unseeded)
    async for c in _client(app):
        r = await c.post("/sparql", data=update, headers={"Authorization": f"Bearer {token}"})
        assert r.status_code == 204


async def test_get_token_says_whether_a_token_is_the_services_and_writes_nothing(client):
    before = (await client.get("/sparql", params={"query": "SELECT (COUNT(*) AS ?n) "
                                                   "WHERE { ?s ?p ?o }"})).json()
    r = await client.get("/token", headers=AUTH)
    assert r.status_code == 204 and r.content == b""
    r = await client.get("/token")
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert r.json()["errors"] == [{"loc": ["header", "Authorization"], "msg": "missing bearer token"}]
    r = await client.get("/token", headers={"Authorization": f"Bearer {TOKEN}x"})
    assert r.status_code == 403
    assert r.json()["errors"] == [{"loc": ["header", "Authorization"], "msg": "wrong bearer token"}]
    after = (await client.get("/sparql", params={"query": "SELECT (COUNT(*) AS ?n) "
                                                  "WHERE { ?s ?p ?o }"})).json()
    assert after == before


async def test_token_never_reaches_the_logs(client, caplog):
    caplog.set_level(logging.DEBUG)
    update = {"update": f'INSERT DATA {{ <{EX}t> <{EX}p> "1" }}'}
    assert (await client.post("/sparql", data=update, headers=AUTH)).status_code == 204
    bad = {"Authorization": f"Bearer {TOKEN}x"}
    assert (await client.post("/sparql", data=update, headers=bad)).status_code == 403
    assert caplog.records  # the requests were logged at all (httpx, the service)...
    assert TOKEN not in caplog.text  # ...but never the token


def test_redaction_filter_removes_the_token():
    records: list[str] = []

    class Keep(logging.Handler):
        def emit(self, record):
            records.append(self.format(record))

    handler = Keep()
    handler.addFilter(RedactToken(TOKEN))
    logger = logging.getLogger("test_server_app.redaction")
    logger.addHandler(handler)
    try:
        logger.warning("client sent %s", f"Authorization: Bearer {TOKEN}")
    finally:
        logger.removeHandler(handler)
    assert records == ["client sent Authorization: Bearer [redacted]"]


class Recorder:
    def __init__(self, name, log, fail=False):
        self.name, self.log, self.fail = name, log, fail

    async def start(self):
        if self.fail:
            raise RuntimeError(f"{self.name} cannot start")
        self.log.append(("start", self.name))

    async def stop(self):
        self.log.append(("stop", self.name))


async def test_startables_start_after_the_kb_and_stop_in_reverse(tmp_path):
    log: list = []

    def factory(name):
        def make(app):
            assert app.state.kb is not None  # the knowledge base is already open
            return Recorder(name, log)
        return make

    app = create_app(make_settings(tmp_path), open_kb=open_unseeded,
                     startables=(factory("a"), factory("b")))
    async for c in _client(app):
        assert (await c.get("/health")).status_code == 200
        assert log == [("start", "a"), ("start", "b")]
    assert log[2:] == [("stop", "b"), ("stop", "a")]


async def test_a_failing_startable_undoes_the_others(tmp_path):
    log: list = []
    app = create_app(make_settings(tmp_path), open_kb=open_unseeded,
                     startables=(lambda app: Recorder("a", log),
                                 lambda app: Recorder("b", log, fail=True)))
    with pytest.raises(RuntimeError, match="b cannot start"):
        async for _ in _client(app):
            pass
    assert log == [("start", "a"), ("stop", "a")]
    from ontology import KnowledgeError
    with pytest.raises(KnowledgeError, match="closed"):
        app.state.kb.query("ASK { ?s ?p ?o }")


async def test_device_layer_runs_for_the_apps_lifetime(seeded_settings):
    # The default STARTABLES include the device layer: with the simulated adapter, its
    # registry is on app.state.devices while the app runs.
    app = create_app(seeded_settings.model_copy(update={"device_adapters": "simulated"}))
    async for c in _client(app):
        assert (await c.get("/health")).status_code == 200
        assert app.state.devices is not None
        assert app.state.startables and type(app.state.startables[0]).__name__ == "DeviceService"
    assert app.state.startables[0].registry is None  # stopped with the app
