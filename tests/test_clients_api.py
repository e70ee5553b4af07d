"""The typed Python clients against the service: the sync client over a real ``cassia serve``
process (token found in the data directory), the async one in-process over httpx's
ASGITransport. Results are the server's own pydantic models; failures are CassiaError with
the problem+json details."""
from __future__ import annotations

import csv
import io

import httpx
import pytest
import rdflib

from clients.client import AsyncCassiaClient, CassiaClient, CassiaError, SparqlResult
from server.app import create_app
from server.schemas.resources import Actor, Object
from server.schemas.services import ServiceOffer, ServiceRequest
from server.schemas.state import State
from server.settings import Settings
from test_clients_support import free_port, seeded_copy, service  # noqa: F401

SERVICE = "unpack_groceries_service"
ONT = "http://cassia.dev/ont#"


@pytest.fixture
def client(service, monkeypatch):
    for name in ("CASSIA_URL", "CASSIA_API_TOKEN", "CASSIA_DATA_DIR"):
        monkeypatch.delenv(name, raising=False)
    with CassiaClient(service.url, data_dir=service.data_dir, timeout=60) as c:
        yield c


def test_configuration_from_the_environment(service, monkeypatch, tmp_path):
    monkeypatch.setenv("CASSIA_URL", service.url + "/")
    monkeypatch.setenv("CASSIA_DATA_DIR", str(service.data_dir))
    monkeypatch.delenv("CASSIA_API_TOKEN", raising=False)
    with CassiaClient() as c:
        assert c.url == service.url and c.token == service.token
        assert c.health().status == "ok"
    monkeypatch.setenv("CASSIA_API_TOKEN", "from-env")
    assert CassiaClient().token == "from-env"
    assert CassiaClient(token="explicit").token == "explicit"
    monkeypatch.delenv("CASSIA_API_TOKEN")
    assert CassiaClient(data_dir=tmp_path).token is None  # no token file there


def test_resources_are_typed_by_the_server_schemas(client):
    actors = client.actors.list()
    assert all(isinstance(a, Actor) for a in actors)
    capdi = client.actors.get("CAPDI")
    assert capdi == next(a for a in actors if a.id == "CAPDI")
    assert "Transport" in capdi.capabilities and capdi.base is not None
    pick = client.capabilities.get("PickAndPlace")
    assert {"Manipulation", "Operation"} <= set(pick.ancestors)
    assert "CAPDI" in client.capable_actors("Transport")
    assert {s.id for s in client.surfaces.list()} >= {"table", "fridge_shelf"}
    recipe = client.recipes.get("unpack_groceries")
    assert recipe.realizes == SERVICE and len(recipe.tasks) == 14


def test_object_lifecycle_and_errors(client, service):
    mug = client.objects.create(Object(id="mug", type="GroceryItem", mass=0.3, width=0.08))
    assert isinstance(mug, Object) and mug.mass == 0.3
    assert client.objects.update("mug", {"mass": 0.35}).width == 0.08  # only mass changed
    with pytest.raises(CassiaError) as err:
        client.objects.create({"id": "mug"})
    assert err.value.status == 409 and err.value.errors[0]["loc"] == ["body", "id"]
    with pytest.raises(CassiaError) as err:
        client.objects.create({"id": "cup", "mass": -1})
    assert err.value.status == 422 and ["body", "mass"] in [e["loc"] for e in err.value.errors]
    assert err.value.title == "Unprocessable Entity" and err.value.instance == "/objects"
    with CassiaClient(service.url, token="wrong") as bad:
        with pytest.raises(CassiaError) as err:
            bad.objects.delete("mug")
        assert err.value.status == 403
    assert client.objects.delete("mug") is None
    with pytest.raises(CassiaError) as err:
        client.objects.get("mug")
    assert err.value.status == 404 and not err.value.unreachable


def test_taking_an_actor_offline_changes_offers_and_state(client):
    def offered() -> bool:
        offers = client.offers()
        assert all(isinstance(o, ServiceOffer) for o in offers)
        return next(o for o in offers if o.recipe == "unpack_groceries").possible

    assert offered()
    before = client.state()
    event = client.set_available("CAPDI", False)
    try:
        assert event.entity == "CAPDI" and event.value is False
        assert client.state().actors["CAPDI"] is False
        assert not offered()
        offer = next(o for o in client.offers() if o.recipe == "unpack_groceries")
        assert "Transport" in offer.missing
        # the past is kept: the state before the event still has CAPDI available
        assert isinstance(before, State)
        assert client.state(before.time).actors["CAPDI"] is True
        assert any(e.event == event.event for e in client.events("CAPDI", "availability"))
    finally:
        client.set_available("CAPDI", True)
    assert offered()


def test_composition_ranks_capable_actors_by_competence(client):
    composition = client.composition(SERVICE)
    assert composition.recipe == "unpack_groceries" and len(composition.tasks) == 14
    ancestors = {c.id: set(c.ancestors) for c in client.capabilities.list()}
    implied = {a.id: set().union(*(ancestors[c] for c in a.capabilities or []))
               for a in client.actors.list()}
    for task in composition.tasks:
        factors = [c.factor for c in task.candidates]
        assert factors == sorted(factors, reverse=True)
        # every actor whose capabilities imply the task's, and no other
        assert {c.actor for c in task.candidates} == \
            {a for a, caps in implied.items() if task.capability in caps}
        if task.chosen is not None:
            assert task.chosen == task.candidates[0].actor and task.candidates[0].factor > 0


def test_proactive_offer_declined_cannot_be_accepted(client):
    proposals = {p.id: p for p in client.proposals()}
    # the seeded kitchen has the grocery box on the table: unpacking is proposed
    rule = next(p for p in proposals.values() if p.service == SERVICE)
    assert rule.status == "proposed"
    assert client.decline_proposal(rule.id).status == "declined"
    assert {p.id: p.status for p in client.proposals()}[rule.id] == "declined"
    with pytest.raises(CassiaError) as err:
        client.accept_proposal(rule.id)
    assert err.value.status == 409


def test_service_request_plans_every_recipe_task(client):
    request = client.request_service(SERVICE, {"method": "auction"})
    assert isinstance(request, ServiceRequest) and request.recipe == "unpack_groceries"
    tasks = {t.id for t in client.recipes.get("unpack_groceries").tasks}
    assignments = request.schedule["assignments"]
    assert {a["task"] for a in assignments} == tasks
    capable = set(client.capable_actors("Transport"))
    transport = {t.id for t in client.recipes.get("unpack_groceries").tasks
                 if t.capability == "Transport"}
    assert all(a["robot"] in capable for a in assignments if a["task"] in transport)
    assert client.service_request(request.id) == request
    with pytest.raises(CassiaError) as err:
        client.request_service("no_such_service")
    assert err.value.status == 404
    # A second request while the first still moves the groceries: refused, saying why.
    with pytest.raises(CassiaError) as err:
        client.request_service(SERVICE)
    assert err.value.status == 409 and "still to be moved" in err.value.errors[0]["msg"]
    client.cancel_execution(request.execution)
    list(client.execution_events(request.execution))  # the stream ends with the execution


def test_execution_events_and_cancel(client):
    request = client.request_service(SERVICE, {"method": "auction"})
    cancelled = client.cancel_execution(request.execution)
    assert cancelled.id == request.execution and cancelled.request == request.id
    events = list(client.execution_events(request.execution))  # the whole stream, then it ends
    assert events[0].event == "execution_started"
    assert events[-1].event == "execution_finished"
    assert events[-1].json()["status"] == "cancelled"
    execution = client.execution(request.execution)
    assert execution.status == "cancelled"
    assert any(t.state in ("cancelled", "aborted") for t in execution.tasks.values())
    assert request.execution in {e.id for e in client.executions()}
    with pytest.raises(CassiaError) as err:
        client.cancel_execution(request.execution)
    assert err.value.status == 409


def test_sparql_rows_agree_with_rest(client):
    result = client.sparql(f"PREFIX c: <{ONT}> SELECT ?o ?m WHERE {{ ?o c:mass ?m }}")
    assert isinstance(result, SparqlResult) and result.vars == ["o", "m"]
    by_sparql = {row["o"].rpartition("#")[2]: row["m"] for row in result.rows}
    by_rest = {o.id: o.mass for o in client.objects.list() if o.mass is not None}
    assert by_sparql == by_rest and len(by_rest) >= 6  # typed literals come back as float
    rows = client.sparql("SELECT ?s WHERE { ?s ?p ?o } LIMIT 3").rows
    assert len(rows) == 3 and all(isinstance(r["s"], str) for r in rows)
    assert client.sparql("ASK { ?s ?p ?o }").boolean is True
    with pytest.raises(CassiaError) as err:
        client.sparql("SELEC nonsense")
    assert err.value.status == 400


def test_sparql_text_formats(client):
    masses = {o.id: o.mass for o in client.objects.list() if o.mass is not None}
    select = f"PREFIX c: <{ONT}> SELECT ?o ?m WHERE {{ ?o c:mass ?m }}"
    rows = list(csv.reader(io.StringIO(client.sparql_text(select, "csv"))))
    assert rows[0] == ["o", "m"]
    assert {o.rpartition("#")[2]: float(m) for o, m in rows[1:]} == masses
    construct = f"PREFIX c: <{ONT}> CONSTRUCT {{ ?o c:mass ?m }} WHERE {{ ?o c:mass ?m }}"
    graph = rdflib.Graph().parse(data=client.sparql_text(construct, "turtle"), format="turtle")
    assert {(str(o).rpartition("#")[2], m.toPython())
            for o, _, m in graph} == set(masses.items())
    nt = rdflib.Graph().parse(data=client.sparql_text(construct, "nt"), format="nt")
    assert len(nt) == len(masses)
    with pytest.raises(ValueError, match="format must be one of"):
        client.sparql_text("ASK {}", "yaml")


def test_sparql_update_needs_the_token(client, service):
    client.sparql_update("INSERT DATA { <urn:cassia:t> <urn:cassia:p> 'v' }")
    assert client.sparql("ASK { <urn:cassia:t> <urn:cassia:p> 'v' }").boolean
    with CassiaClient(service.url, token=None, data_dir=service.data_dir / "none") as anon:
        with pytest.raises(CassiaError) as err:
            anon.sparql_update("INSERT DATA { <urn:cassia:u> <urn:cassia:p> 'v' }")
    assert err.value.status == 401
    assert not client.sparql("ASK { <urn:cassia:u> ?p ?o }").boolean


def test_check_token_tells_the_services_token_from_others(client, service):
    assert client.check_token() is None
    with CassiaClient(service.url, token=None, data_dir=service.data_dir / "none") as anon:
        with pytest.raises(CassiaError) as none:
            anon.check_token()
    with CassiaClient(service.url, token=service.token + "x") as wrong:
        with pytest.raises(CassiaError) as bad:
            wrong.check_token()
    assert (none.value.status, bad.value.status) == (401, 403)
    assert bad.value.errors == [{"loc": ["header", "Authorization"], "msg": "wrong bearer token"}]


def test_graph_store_round_trip(client):
    history = "http://cassia.dev/graph/history"
    before = client.graph(history)
    knife = (rdflib.URIRef("urn:cassia:knife"), rdflib.URIRef("urn:cassia:shade"),
             rdflib.Literal("steel"))
    try:
        client.put_graph(history, [knife], replace=False)  # added: the history stays
        assert set(client.graph(history)) == set(before) | {knife}
        assert knife in client.graph()  # the default graph is the union
        client.put_graph(history, [knife])  # replaced
        assert set(client.graph(history)) == {knife}
        with pytest.raises(CassiaError) as err:
            client.graph("urn:cassia:no-such-graph")
        assert err.value.status == 404 and err.value.errors[0]["loc"] == ["query", "graph"]
        client.delete_graph(history)
        assert len(client.graph(history)) == 0
    finally:
        client.put_graph(history, before)  # as it was, for the other tests
    assert set(client.graph(history)) == set(before)


def test_unreachable_service_is_a_cassia_error():
    with CassiaClient(f"http://127.0.0.1:{free_port()}", timeout=2) as c:
        with pytest.raises(CassiaError) as err:
            c.health()
    assert err.value.unreachable and err.value.status is None
    assert "unreachable" in str(err.value)


@pytest.mark.anyio
@pytest.mark.parametrize("anyio_backend", ["asyncio"])
async def test_async_client_in_process(tmp_path, anyio_backend):
    base = tmp_path / "base"
    settings = Settings(data_dir=seeded_copy(base, tmp_path / "data"), api_token="t0ken",
                        device_adapters="")
    app = create_app(settings)
    async with app.router.lifespan_context(app):
        transport = httpx.ASGITransport(app=app)
        async with AsyncCassiaClient("http://cassia.test", token="t0ken",
                                     transport=transport) as c:
            assert (await c.health()).status == "ok"
            actors = await c.actors.list()
            assert "M0" in {a.id for a in actors}
            request = await c.request_service(SERVICE)
            assert isinstance(request, ServiceRequest) and request.schedule["assignments"]
            rows = (await c.sparql(f"SELECT ?m WHERE {{ <http://cassia.dev/data#sugar> "
                                   f"<{ONT}mass> ?m }}")).rows
            assert rows == [{"m": (await c.objects.get("sugar")).mass}]
            with pytest.raises(CassiaError) as err:
                await c.actors.get("R2D2")
            assert err.value.status == 404 and err.value.errors[0]["loc"] == ["path", "id"]
