"""The simulated execution beyond the paper's recipe: places a user added (with a position, or
over no surface of the kitchen), objects the kitchen does not have, robots the knowledge base
says cannot hold an object, and an object recorded on a spot that is part of a kitchen
surface; once end to end through the REST API."""
from __future__ import annotations

import numpy as np
import pytest

import planner
from planner.scenario import scenario_dict
from server.sim_executor import simulable, start_state
from simulator.executor import ExecutionError, execute, single_agent_policy
from simulator.suitability.kitchen_policy import kitchen_handover_policy
from test_server_support import (AUTH, _client, add_service_recipe,  # noqa: F401
                                 anyio_backend, request_to_its_end, seeded_settings,
                                 seeded_template)

SPOT = [-0.2, 0.1, 0.8]         # on the table, between M1's base and the box
NOWHERE = [2.0, 2.0, 1.0]       # over no surface of the kitchen


def _problem(tasks: list[dict]) -> dict:
    base = planner.load_scenario("kitchen-sim1").to_dict()
    return {"name": "kitchen-sim1",
            "locations": {**base["locations"], "table_spot": SPOT, "windowsill": NOWHERE},
            # as the knowledge base declares reach: M1 reaches the spot, M0 the windowsill
            "robots": [{**r, "reach": r["reach"] + {"M0": ["windowsill"],
                                                    "M1": ["table_spot"]}.get(r["id"], [])}
                       for r in base["robots"] if r["id"] in ("M0", "M1", "CAPDI")],
            "tasks": tasks}


def _task(ident: str, obj: str, location: str, **extra) -> dict:
    return {"id": ident, "capability": "PickAndPlace", "duration": 30.0, "location": location,
            "action": "put", "object": obj, **extra}


def test_a_new_place_is_put_at_and_one_over_no_surface_fails_its_task_naming_it():
    # used to stop the whole run with KeyError: 'table_spot' (no slot table for it); and a
    # handover was offered to CAPDI, which the problem says cannot hold the coffee
    problem = _problem([
        _task("a", "coffee", "table_spot", meta={"cannot_hold": {"CAPDI": "gripper too small"}}),
        _task("b", "juice", "windowsill")])
    schedule = {"assignments": [{"task": "a", "robot": "M1", "start": 0.0, "finish": 30.0},
                                {"task": "b", "robot": "M0", "start": 0.0, "finish": 30.0}]}
    offered = {}

    def policy(task, waypoints, current, free, kitchen):
        offered[task["id"]] = list(free)
        return single_agent_policy(task, waypoints, current, free, kitchen)

    seen: dict[str, list] = {}
    result = execute(schedule, planner.Problem.from_dict(problem), handover_policy=policy,
                     on_event=lambda ev: seen.setdefault(ev["event"], []).append(ev))
    a, b = result.records["a"], result.records["b"]
    assert a.ok and a.final_surface == "table", (a.error, a.final_surface)
    put = [e for e in seen["object_moved"] if e["object"] == "coffee"][-1]["position"]
    assert np.linalg.norm(np.array(put[:2]) - SPOT[:2]) < 0.03, put
    assert offered["a"] == []  # M0 is busy with b; CAPDI cannot hold the coffee
    assert not b.ok and "windowsill" in b.error and "no surface" in b.error, b.error
    assert result.objects["juice"] == "box"  # not touched


def test_a_task_after_a_failed_one_is_not_done():
    # M2 cannot reach the sugar in the box; M0's store after it used to go on and put the
    # sugar away from the box, reported done though its task before it failed
    problem = planner.Problem.from_dict(_problem([
        _task("a", "sugar", "right_cupboard_middle"),
        _task("b", "sugar", "left_cupboard_lower", predecessors=["a"])]
    ) | {"robots": [r for r in planner.load_scenario("kitchen-sim1").to_dict()["robots"]
                    if r["id"] in ("M0", "M2")]})
    schedule = {"assignments": [{"task": "a", "robot": "M2", "start": 0.0, "finish": 30.0},
                                {"task": "b", "robot": "M0", "start": 30.0, "finish": 60.0}]}
    result = execute(schedule, problem)
    a, b = result.records["a"], result.records["b"]
    assert not a.ok and "M2" in a.error and "reach" in a.error, a.error
    assert not b.ok and b.error == "task a before it was not done", b.error
    assert result.objects["sugar"] == "box"


def test_an_object_the_kitchen_does_not_have_is_refused_naming_it():
    problem = planner.Problem.from_dict(_problem([_task("a", "cup", "table_left")]))
    schedule = {"assignments": [{"task": "a", "robot": "M1", "start": 0.0, "finish": 30.0}]}
    with pytest.raises(ExecutionError, match=r"problem\.tasks\[0\]\.object: 'cup'"):
        execute(schedule, problem)


def test_auto_simulates_a_new_place_over_a_surface_and_replays_one_over_none():
    assert simulable(_problem([_task("a", "coffee", "table_spot")]), "kitchen-sim1")
    assert not simulable(_problem([_task("a", "coffee", "windowsill")]), "kitchen-sim1")
    nowhere = _problem([_task("a", "coffee", "attic")])  # no position at all
    assert not simulable(nowhere, "kitchen-sim1")


def test_an_object_on_a_spot_of_the_table_starts_on_the_table():
    from ontology import KnowledgeBase, crud, state
    from ontology.seed import seed_kitchen

    kb = KnowledgeBase.open(None, seed=False)
    try:
        seed_kitchen(kb)
        crud.create(kb, "surface", {"id": "table_spot", "type": "Location", "part_of": "table",
                                    "position": SPOT})
        crud.create(kb, "surface", {"id": "attic", "type": "Place"})
        state.record_event(kb, "coffee", "location", "table_spot", relation="on")
        state.record_event(kb, "milk", "location", "attic", relation="on")
        start = start_state(kb)
        assert start["coffee"] == "table"  # used to be 'table_spot': the run was replayed
        assert start["milk"] == "attic"    # nothing of the kitchen: it still cannot start so
        assert start["sugar"] == "box"
    finally:
        kb.close()


@pytest.mark.anyio
async def test_a_recipe_to_a_place_added_through_rest_runs_in_physics(seeded_settings):
    from server.app import create_app

    settings = seeded_settings.model_copy(update={"executor": "auto",
                                                  "execution_time_scale": 1000})
    async for client in _client(create_app(settings)):
        r = await client.post("/surfaces", headers=AUTH, json={
            "id": "table_spot", "type": "Location", "part_of": "table", "position": SPOT})
        assert r.status_code == 201, r.text
        m1 = (await client.get("/actors/M1")).json()
        r = await client.patch("/actors/M1", headers=AUTH,
                               json={"reaches": m1["reaches"] + ["table_spot"]})
        assert r.status_code == 200, r.text
        await add_service_recipe(client, "spot_service", "coffee_to_spot", [
            {"id": "a", "capability": "PickAndPlace", "action": "put", "object": "coffee",
             "surface": "table_spot", "location": "table_spot", "duration": 30}])
        view, events = await request_to_its_end(client, "spot_service")
        assert view["status"] == "succeeded", view
        # in physics (auto used to pick it, then stop on KeyError), put down at the spot
        moved = [e for e in events if e["type"] == "object_moved"]
        assert moved and moved[-1]["surface"] == "table", moved  # the kitchen's surface
        assert np.linalg.norm(np.array(moved[-1]["position"][:2]) - SPOT[:2]) < 0.03
        # kept where the recipe says (the kitchen found it on the table, which the spot is
        # part of): it used to be kept "on table", and asking again moved it again
        now = (await client.get("/state")).json()["objects"]
        assert now["coffee"]["surface"] == "table_spot"
        finished = [e for e in events if e["type"] == "task_finished"]
        assert [e["surface"] for e in finished] == ["table_spot"]
        r = await client.post("/services/spot_service/requests", headers=AUTH,
                              json={"method": "auction"})
        assert r.status_code == 409 and r.json()["type"].endswith("nothing-to-do"), r.text



@pytest.mark.parametrize("narrowed, why", [
    (None, ""),
    (("CAPDI", "table_left"), "CAPDI does not reach 'table_left' (the problem's reach), "
                              "where the task ends"),
    (("M0", "box_east"), "M0 does not reach 'box_east' (the problem's reach), where the task "
                         "begins")])
def test_a_split_keeps_to_the_reach_the_problem_declares(narrowed, why):
    """Unpacking the tomato alone, M0 takes it from the box for M1 and hands it to CAPDI,
    which puts it on table_left: their arms can. A problem (the knowledge base) that takes
    table_left out of CAPDI's reach, or box_east out of M0's, used to get the same split:
    handovers followed the physics only. Now the assigned M1 does it all, saying why."""
    data = scenario_dict("kitchen-sim1")
    data["tasks"] = [{**t, "predecessors": []} for t in data["tasks"] if t["id"] == "4"]
    if narrowed:
        robot, place = narrowed
        for r in data["robots"]:
            if r["id"] == robot:
                r["reach"] = [p for p in r["reach"] if p != place]
    schedule = {"assignments": [{"task": "4", "robot": "M1", "start": 0.0, "finish": 30.0}]}
    result = execute(schedule, planner.Problem.from_dict(data),
                     handover_policy=kitchen_handover_policy("kitchen-sim1"))
    record = result.records["4"]
    assert record.ok and record.final_surface == "table", record.error
    if narrowed is None:
        assert record.agents == ["M0", "CAPDI"] and record.notes == []
    else:
        assert record.agents == ["M1"] and record.notes == [f"handover rejected: {why}"]
