"""Objects a user adds to the knowledge base in the simulated kitchen: built as boxes of their
recorded mass and dimensions, placed where they are recorded, carried and put away like the
six groceries; one too wide or too heavy for a robot fails its task naming the limit; one
without dimensions is refused (pybullet) or replayed (auto), saying why."""
from __future__ import annotations

import pytest

import planner
from server.sim_executor import added_objects, simulable
from simulator.executor import execute
from simulator.objects import spec_from_record
from simulator.world import Kitchen
from test_server_support import (AUTH, _client, add_service_recipe,  # noqa: F401
                                 anyio_backend, request_to_its_end, seeded_settings,
                                 seeded_template)

CUP = {"id": "cup", "label": "cup", "mass": 0.3, "width": 0.08, "depth": 0.08, "height": 0.1}


def _problem(obj: str, location: str = "left_cupboard_middle") -> planner.Problem:
    base = planner.load_scenario("kitchen-sim1").to_dict()
    return planner.Problem.from_dict({
        "name": "kitchen-sim1", "locations": base["locations"], "robots": base["robots"],
        "tasks": [{"id": "a", "capability": "PickAndPlace", "duration": 30.0,
                   "location": location, "action": "store", "object": obj}]})


def _one(robot: str) -> dict:
    return {"assignments": [{"task": "a", "robot": robot, "start": 0.0, "finish": 30.0}]}


def test_a_too_wide_or_too_heavy_object_fails_its_task_naming_the_limit():
    # the grasp is a constraint that holds anything: a 0.2 m wide box was carried by a
    # gripper that opens 0.175 m
    for facts, limit in (({"width": 0.2}, "M0's gripper opens 0.175 m: cup is 0.2 m wide"),
                         ({"mass": 2.0}, "M0's payload is 1.3 kg: cup weighs 2.0 kg")):
        spec = spec_from_record({**CUP, **facts})
        kitchen = Kitchen("kitchen-sim1", extra_objects={"cup": spec})
        try:
            result = execute(_one("M0"), _problem("cup"), kitchen=kitchen,
                             start={"cup": "table"})
        finally:
            kitchen.close()
        a = result.records["a"]
        assert not a.ok and a.error == limit, a.error
        assert result.objects["cup"] == "table"  # not touched


def test_an_object_without_dimensions_is_not_built_saying_which():
    from ontology import KnowledgeBase, crud
    from ontology.seed import seed_kitchen

    kb = KnowledgeBase.open(None, seed=False)
    try:
        seed_kitchen(kb)
        crud.create(kb, "object", {k: v for k, v in CUP.items() if k != "depth"})
        crud.create(kb, "object", {**CUP, "id": "mug", "width": 0.0})
        problem = {"name": "x", "robots": [], "locations": {}, "tasks": [
            {"id": t, "object": obj} for t, obj in (("a", "cup"), ("b", "mug"), ("c", "vase"),
                                                   ("d", "sugar"))]}
        built, unbuilt = added_objects(kb, problem)
        assert built == {}
        assert unbuilt == {"cup": "'cup' has no depth in the knowledge base",
                           "mug": "'mug': width must be > 0, the knowledge base says 0.0",
                           "vase": "'vase' is no object of the knowledge base"}
    finally:
        kb.close()


def test_auto_simulates_an_added_object_only_from_a_recorded_location():
    spec = {"cup": spec_from_record(CUP)}
    problem = _problem("cup").to_dict()
    assert simulable(problem, "kitchen-sim1", {"cup": "table"}, spec)
    assert not simulable(problem, "kitchen-sim1", {}, spec)  # built aside: out of reach
    assert not simulable(problem, "kitchen-sim1", {"cup": "table"})  # not built


async def _post_cup_recipe(client, cup: dict) -> None:
    r = await client.post("/objects", headers=AUTH, json=cup)
    assert r.status_code == 201, r.text
    r = await client.post("/state/events", headers=AUTH, json={
        "entity": "cup", "kind": "location", "value": "table", "relation": "on"})
    assert r.status_code == 201, r.text
    await add_service_recipe(client, "cup_service", "store_cup", [
        {"id": "a", "capability": "PickAndPlace", "action": "store", "object": "cup",
         "surface": "left_cupboard_middle", "location": "left_cupboard_middle",
         "duration": 30}])


async def _run(client) -> tuple[dict, list[dict]]:
    return await request_to_its_end(client, "cup_service")


@pytest.mark.anyio
@pytest.mark.parametrize("executor", ["pybullet", "auto"])
async def test_a_cup_added_through_rest_is_stored_in_physics(seeded_settings, executor):
    from server.app import create_app

    settings = seeded_settings.model_copy(update={"executor": executor,
                                                  "execution_time_scale": 1000})
    async for client in _client(create_app(settings)):
        await _post_cup_recipe(client, CUP)
        view, events = await _run(client)
        # it used to end failed: "'cup' is not an item of the kitchen" (pybullet), or be
        # replayed without physics (auto: no object_moved)
        assert view["status"] == "succeeded", view
        moved = [e for e in events if e["type"] == "object_moved"]
        assert moved and moved[-1]["object"] == "cup", moved
        assert moved[-1]["surface"] == "left_cupboard_middle", moved
        now = (await client.get("/state")).json()["objects"]
        assert now["cup"]["surface"] == "left_cupboard_middle", now["cup"]


@pytest.mark.anyio
async def test_a_cup_without_dimensions_is_refused_saying_which(seeded_settings):
    from server.app import create_app

    settings = seeded_settings.model_copy(update={"executor": "pybullet",
                                                  "execution_time_scale": 1000})
    async for client in _client(create_app(settings)):
        await _post_cup_recipe(client, {k: v for k, v in CUP.items() if k != "height"})
        view, events = await _run(client)
        last = events[-1]
        assert last["type"] == "execution_finished" and last["status"] == "failed", last
        assert last["reason"] == "ExecutionRefused", last
        assert last["detail"] == ("'cup' is not an item of the kitchen, and it cannot build "
                                  "it: 'cup' has no height in the knowledge base"), last
        now = (await client.get("/state")).json()["objects"]
        assert now["cup"]["surface"] == "table"  # nothing lost, nothing moved


@pytest.mark.anyio
async def test_auto_replays_a_cup_without_dimensions_saying_why(seeded_settings, caplog):
    from server.app import create_app

    settings = seeded_settings.model_copy(update={"executor": "auto",
                                                  "execution_time_scale": 1000})
    async for client in _client(create_app(settings)):
        await _post_cup_recipe(client, {k: v for k, v in CUP.items() if k != "mass"})
        with caplog.at_level("INFO", logger="server.sim_executor"):
            view, events = await _run(client)
        assert view["status"] == "succeeded", view
        assert not [e for e in events if e["type"] == "object_moved"]  # no physics
        # it was replayed without a word
        assert any(f"execution {view['id']} is replayed: 'cup' is not an item of the kitchen, "
                   "and it cannot build it: 'cup' has no mass in the knowledge base"
                   == r.getMessage() for r in caplog.records), caplog.text


@pytest.mark.anyio
async def test_a_cup_no_robot_can_hold_is_not_planned_naming_the_limits(seeded_settings):
    from server.app import create_app

    async for client in _client(create_app(seeded_settings)):
        await _post_cup_recipe(client, {**CUP, "width": 0.2})
        r = await client.post("/services/cup_service/requests", headers=AUTH, json={})
        assert r.status_code == 409, r.text
        problem = r.json()
        # it said only "no robot has capability 'PickAndPlace@cup'"
        [error] = problem["errors"]
        assert error["loc"] == ["problem", "tasks", 0, "object"], error
        assert error["msg"].startswith("no robot can hold 'cup' for task 'a' ("), error
        # each robot able to pick and place, with its own limit
        assert error["msg"].count("exceeds the gripper opening") == 4, error
        assert "M0: cup (0.2 m wide) exceeds the gripper opening (0.175 m)" in error["msg"]
        assert "no robot can hold 'cup'" in problem["detail"], problem
