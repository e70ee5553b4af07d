"""Proactive offers, in-process on the seeded kitchen (its grocery box stands on the table)."""
from __future__ import annotations

import anyio
import pytest

from server.app import create_app
from test_server_support import (AUTH, _client, anyio_backend, seeded_settings,  # noqa: F401
                                 seeded_template)

pytestmark = pytest.mark.anyio
RULE = "groceries_on_table"


@pytest.fixture
async def kitchen(seeded_settings):
    async for c in _client(create_app(seeded_settings.model_copy(
            update={"execution_time_scale": 1000}))):
        yield c


async def move(client, entity, surface, relation="on"):
    r = await client.post("/state/events", headers=AUTH, json={
        "entity": entity, "kind": "location", "value": surface, "relation": relation})
    assert r.status_code == 201, r.text


async def proposals(client):
    return {p["id"]: p for p in (await client.get("/services/proposals")).json()}


async def test_box_on_table_proposes_unpacking(kitchen):
    state = (await kitchen.get("/state")).json()["objects"]
    assert state["box"] == {"relation": "on", "surface": "table"}
    found = await proposals(kitchen)
    assert found[RULE]["service"] == "unpack_groceries_service"
    assert found[RULE]["status"] == "proposed"
    # Context gone (the box is put away in the cupboard): no proposal.
    await move(kitchen, "box", "left_cupboard_lower")
    assert RULE not in await proposals(kitchen)


async def test_decline_then_the_context_returns(kitchen):
    assert (await kitchen.post(f"/services/proposals/{RULE}/decline")).status_code == 401
    r = await kitchen.post(f"/services/proposals/{RULE}/decline", headers=AUTH)
    assert r.status_code == 200 and r.json()["status"] == "declined"
    assert (await proposals(kitchen))[RULE]["status"] == "declined"
    assert (await kitchen.post(f"/services/proposals/{RULE}/accept",
                               headers=AUTH)).status_code == 409
    await move(kitchen, "box", "left_cupboard_lower")  # the context ends...
    assert RULE not in await proposals(kitchen)
    await move(kitchen, "box", "table")  # ...and arises again: proposed afresh
    assert (await proposals(kitchen))[RULE]["status"] == "proposed"


async def test_two_answers_at_once_the_second_is_refused(kitchen, monkeypatch):
    """Two tabs decline at the same moment: one answer is kept, the other is told it came
    second (both used to pass the 'still proposed' check before either was stored). The
    check is made slow, so that the answers overlap on any machine."""
    import time

    from server import proactive

    found = proactive.proposals

    def slow(*args, **kwargs):
        out = found(*args, **kwargs)
        time.sleep(0.3)  # in the worker thread, after the check
        return out
    monkeypatch.setattr(proactive, "proposals", slow)
    results = []

    async def decline():
        results.append(await kitchen.post(f"/services/proposals/{RULE}/decline",
                                          headers=AUTH))
    async with anyio.create_task_group() as tg:
        for _ in range(4):
            tg.start_soon(decline)
    assert sorted(r.status_code for r in results) == [200, 409, 409, 409], \
        [r.text for r in results]


@pytest.fixture
async def slow_kitchen(seeded_settings):
    """Executions at real time: the accepted service is still unpacking (its context, the
    groceries in the box, still holds) while the test looks at the proposal."""
    async for c in _client(create_app(seeded_settings.model_copy(
            update={"execution_time_scale": 1}))):
        yield c


async def test_accept_requests_the_service(slow_kitchen):
    kitchen = slow_kitchen
    r = await kitchen.post(f"/services/proposals/{RULE}/accept", headers=AUTH)
    assert r.status_code == 201, r.text
    assert r.json()["service"] == "unpack_groceries_service" and r.json()["execution"]
    assert (await proposals(kitchen))[RULE]["status"] == "accepted"
    assert (await kitchen.get(r.headers["location"])).json()["id"] == r.json()["id"]


async def test_an_acceptance_cancelled_before_the_work_is_done_is_proposed_again(
        slow_kitchen):
    """Accepted, then its execution cancelled with the groceries still in the box on the
    table: the need is still there, so the proposal is back (it used to stay "accepted"
    and was never proposed again while the box stood there). A decline, by contrast, holds."""
    kitchen = slow_kitchen
    r = await kitchen.post(f"/services/proposals/{RULE}/accept", headers=AUTH)
    assert r.status_code == 201, r.text
    execution = r.json()["execution"]
    assert (await proposals(kitchen))[RULE]["status"] == "accepted"
    await kitchen.post(f"/executions/{execution}/cancel", headers=AUTH)
    with anyio.fail_after(60):  # a bound, not a measure
        while (await kitchen.get(f"/executions/{execution}")).json()["status"] == "running":
            await anyio.sleep(0.01)
    assert (await proposals(kitchen))[RULE]["status"] == "proposed"
    r = await kitchen.post(f"/services/proposals/{RULE}/decline", headers=AUTH)
    assert r.status_code == 200, r.text
    assert (await proposals(kitchen))[RULE]["status"] == "declined"


async def test_an_acceptance_lapses_by_its_own_request_alone(slow_kitchen):
    """Another execution of the same service failing beside the accepted one (a second
    recipe with other robots, say) leaves the acceptance standing while its own request
    runs; it used to be judged by the service's latest execution, so it lapsed. Its own
    execution cancelled, it lapses."""
    from server.execution_record import Execution

    kitchen = slow_kitchen
    r = await kitchen.post(f"/services/proposals/{RULE}/accept", headers=AUTH)
    assert r.status_code == 201, r.text
    mine = r.json()
    assert mine["proposal"] == RULE
    assert (await kitchen.get(f"/requests/{mine['id']}")).json()["proposal"] == RULE
    runner = kitchen._transport.app.state.executions
    runner.executions["beside"] = Execution(id="beside", request="beside",
                                            recipe=mine["recipe"], schedule={}, problem={},
                                            status="failed")
    assert (await proposals(kitchen))[RULE]["status"] == "accepted"
    await kitchen.post(f"/executions/{mine['execution']}/cancel", headers=AUTH)
    with anyio.fail_after(60):  # a bound, not a measure
        while (await kitchen.get(f"/executions/{mine['execution']}")).json()["status"] \
                == "running":
            await anyio.sleep(0.01)
    assert (await proposals(kitchen))[RULE]["status"] == "proposed"


async def test_no_proposal_while_the_service_already_runs(slow_kitchen):
    kitchen = slow_kitchen
    assert (await proposals(kitchen))[RULE]["status"] == "proposed"
    r = await kitchen.post("/services/unpack_groceries_service/requests", json={},
                           headers=AUTH)
    assert r.status_code == 201, r.text
    # The box is still on the table, but its groceries are being unpacked already.
    assert RULE not in await proposals(kitchen)
    assert (await kitchen.post(f"/services/proposals/{RULE}/accept",
                               headers=AUTH)).status_code == 404
    await kitchen.post(f"/executions/{r.json()['execution']}/cancel", headers=AUTH)
    with anyio.fail_after(60):  # a bound, not a measure: the cancel lands in a few turns
        while (await kitchen.get(f"/executions/{r.json()['execution']}")).json()["status"] \
                == "running":
            await anyio.sleep(0.01)
    assert (await proposals(kitchen))[RULE]["status"] == "proposed"  # nothing moved: again


async def test_no_proposal_for_a_service_not_offered(kitchen):
    for actor in (await kitchen.get("/capabilities/PickAndPlace/actors")).json():
        r = await kitchen.post("/state/events", headers=AUTH,
                               json={"entity": actor, "kind": "availability", "value": False})
        assert r.status_code == 201
    assert RULE not in await proposals(kitchen)
    r = await kitchen.post(f"/services/proposals/{RULE}/accept", headers=AUTH)
    assert r.status_code == 404
