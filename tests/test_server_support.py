"""Shared fixtures of the server tests (no tests here): the app in-process over httpx's
ASGITransport, on the real knowledge base in a temporary directory."""
from __future__ import annotations

import json
from collections.abc import AsyncIterator

import httpx
import pytest

from ontology import KnowledgeBase
from server.app import create_app
from server.knowledge import KB_FILE
from server.settings import Settings

TOKEN = "test-token-5f1c9a"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
EX = "http://example.org/test#"


def open_unseeded(settings: Settings) -> KnowledgeBase:
    """The real knowledge base without the kitchen seed (fast: no reasoner run)."""
    return KnowledgeBase.open(settings.data_dir / KB_FILE, seed=False)


def make_settings(tmp_path, **overrides) -> Settings:
    """Test settings: the known token, no device adapters (their background state events
    would make counts in these tests race; the devices have their own tests), and the replay
    executor, whose timeline is the schedule's (the physics executors have their own tests)."""
    return Settings(**{"data_dir": tmp_path / "data", "api_token": TOKEN,
                       "device_adapters": "", "executor": "replay", **overrides})


@pytest.fixture
def anyio_backend() -> str:
    return "asyncio"


async def _client(app) -> AsyncIterator[httpx.AsyncClient]:
    async with app.router.lifespan_context(app):
        transport = httpx.ASGITransport(app=app, raise_app_exceptions=False)
        async with httpx.AsyncClient(transport=transport, base_url="http://cassia.test") as c:
            yield c


@pytest.fixture
async def app(tmp_path):
    return create_app(make_settings(tmp_path, sparql_timeout_s=1.0), open_kb=open_unseeded)


@pytest.fixture
async def client(app) -> AsyncIterator[httpx.AsyncClient]:
    async for c in _client(app):
        yield c


@pytest.fixture(scope="session")
def seeded_template(tmp_path_factory):
    """A knowledge-base file seeded with the kitchen once per session (seeding runs the
    reasoner); tests copy it rather than seed again."""
    path = tmp_path_factory.mktemp("seeded") / KB_FILE
    KnowledgeBase.open(path, seed=True).close()
    return path


@pytest.fixture
def seeded_settings(tmp_path, seeded_template) -> Settings:
    """Settings whose data directory holds a fresh copy of the seeded knowledge base."""
    import shutil

    settings = make_settings(tmp_path)
    settings.data_dir.mkdir(parents=True)
    shutil.copy(seeded_template, settings.data_dir / KB_FILE)
    return settings


async def add_service_recipe(client: httpx.AsyncClient, service: str, recipe: str,
                             tasks: list[dict]) -> None:
    """A new service (REST has no route for services: SPARQL Update) and a recipe realizing
    it with ``tasks``."""
    r = await client.post("/sparql", headers=AUTH, data={"update": (
        "INSERT DATA { GRAPH <http://cassia.dev/graph/instances> { "
        f"<http://cassia.dev/data#{service}> a <http://cassia.dev/ont#Service> }} }}")})
    assert r.status_code == 204, r.text
    r = await client.post("/recipes", headers=AUTH, json={
        "id": recipe, "realizes": service, "tasks": tasks})
    assert r.status_code == 201, r.text


async def request_to_its_end(client: httpx.AsyncClient, service: str
                             ) -> tuple[dict, list[dict]]:
    """Request ``service`` (planned by auction), read its execution's event stream to its
    end: the execution as ``GET /executions/{id}`` then answers it, and its events."""
    import anyio

    r = await client.post(f"/services/{service}/requests", headers=AUTH,
                          json={"method": "auction"})
    assert r.status_code == 201, r.text
    execution = r.json()["execution"]
    with anyio.fail_after(120):  # a bound, not a measure: the stream ends with the execution
        text = (await client.get(f"/executions/{execution}/events")).text
    events = [json.loads(line[5:]) for line in text.splitlines() if line.startswith("data:")]
    return (await client.get(f"/executions/{execution}")).json(), events
