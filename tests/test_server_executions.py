"""Executions, in-process on the seeded kitchen: request → schedule → execution → state update,
the server-sent event stream, episodic memory queried by SPARQL, cancelling, and overlapping
executions."""
from __future__ import annotations

import json

import anyio
import pytest

from server.app import create_app
from test_server_support import (AUTH, _client, anyio_backend, seeded_settings,  # noqa: F401
                                 seeded_template)

pytestmark = pytest.mark.anyio
SERVICE = "unpack_groceries_service"
ACTIONS = """PREFIX cassia: <http://cassia.dev/ont#>
SELECT ?task ?who ?outcome WHERE { ?a a cassia:ExecutedAction ; cassia:executesTask ?task ;
  cassia:performedBy ?who ; cassia:outcome ?outcome }"""


def app_at(settings, scale):
    return create_app(settings.model_copy(update={"execution_time_scale": scale}))


def parse_sse(text: str) -> list[dict]:
    events = []
    for block in text.replace("\r\n", "\n").split("\n\n"):
        data = [line[5:].strip() for line in block.split("\n") if line.startswith("data:")]
        if data:
            events.append(json.loads("\n".join(data)))
    return events


async def request(client) -> dict:
    r = await client.post(f"/services/{SERVICE}/requests", json={"method": "auction"},
                          headers=AUTH)
    assert r.status_code == 201, r.text
    return r.json()


async def wait_for(client, execution, predicate, limit_s=20.0):
    with anyio.fail_after(limit_s):
        while True:
            view = (await client.get(f"/executions/{execution}")).json()
            if predicate(view):
                return view
            await anyio.sleep(0.02)


async def actions(client) -> list[tuple[str, str, str]]:
    r = await client.get("/sparql", params={"query": ACTIONS})
    return sorted((b["task"]["value"].rsplit("#", 1)[-1], b["who"]["value"].rsplit("#", 1)[-1],
                   b["outcome"]["value"]) for b in r.json()["results"]["bindings"])


async def test_request_to_execution_to_state(seeded_settings):
    async for client in _client(app_at(seeded_settings, 3000)):
        before = (await client.get("/state")).json()["objects"]
        record = await request(client)
        # The stream replays from the first event and ends with the execution.
        r = await client.get(f"/executions/{record['execution']}/events")
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/event-stream")
        events = parse_sse(r.text)
        assignments = record["schedule"]["assignments"]
        assert events[0]["type"] == "execution_started"
        assert events[-1] == {**events[-1], "type": "execution_finished", "status": "succeeded"}
        assert [e["seq"] for e in events] == list(range(len(events)))
        assert len(events) == 2 * len(assignments) + 2
        for a in assignments:
            started = [i for i, e in enumerate(events)
                       if e["type"] == "task_started" and e["task"] == a["task"]]
            finished = [i for i, e in enumerate(events)
                        if e["type"] == "task_finished" and e["task"] == a["task"]]
            assert len(started) == len(finished) == 1 and started[0] < finished[0]
            assert events[started[0]]["robot"] == a["robot"]
        # Predecessors finish before their successors start.
        at = {(e["type"], e.get("task")): i for i, e in enumerate(events)}
        for task in record["problem"]["tasks"]:
            for p in task["predecessors"]:
                assert at[("task_finished", p)] < at[("task_started", task["id"])]

        view = (await client.get(f"/executions/{record['execution']}")).json()
        assert view["status"] == "succeeded"
        assert {t["state"] for t in view["tasks"].values()} == {"succeeded"}
        assert view["schedule"] == record["schedule"] and "stn" in view["schedule"]

        # Episodic memory: one action per task, by the robot the schedule chose.
        expected = sorted((f"unpack_groceries.task_{a['task']}", a["robot"], "succeeded")
                          for a in assignments)
        assert await actions(client) == expected

        # Each object ends on the surface of its last task: inside the fridge, on a shelf.
        last: dict[str, tuple[float, str]] = {}
        finish = {a["task"]: a["finish"] for a in assignments}
        for task in record["problem"]["tasks"]:
            if task.get("object"):
                last[task["object"]] = max(last.get(task["object"], (-1, "")),
                                           (finish[task["id"]], task["surface"]))
        now = (await client.get("/state")).json()["objects"]
        for obj, (_, surface) in last.items():
            relation = "inside" if surface == "fridge" else "on"
            assert now[obj] == {"relation": relation, "surface": surface}, obj
        assert any(before[obj]["surface"] != now[obj]["surface"] for obj in last)


async def test_cancel_stops_cleanly(seeded_settings):
    async for client in _client(app_at(seeded_settings, 1)):  # real time: tasks take 30 s
        before = (await client.get("/state")).json()["objects"]
        record = await request(client)
        ex = record["execution"]
        view = await wait_for(client, ex, lambda v: any(t["state"] == "running"
                                                        for t in v["tasks"].values()))
        running = sorted(k for k, t in view["tasks"].items() if t["state"] == "running")
        assert (await client.post(f"/executions/{ex}/cancel")).status_code == 401
        r = await client.post(f"/executions/{ex}/cancel", headers=AUTH)
        assert r.status_code == 202
        view = await wait_for(client, ex, lambda v: v["status"] == "cancelled")
        states = {k: t["state"] for k, t in view["tasks"].items()}
        assert sorted(k for k, s in states.items() if s == "aborted") == running
        assert set(states.values()) <= {"aborted", "cancelled"}
        assert sorted(t for t, _, o in await actions(client) if o == "aborted") == sorted(
            f"unpack_groceries.task_{k}" for k in running)
        assert all(o == "aborted" for _, _, o in await actions(client))
        assert (await client.get("/state")).json()["objects"] == before  # nothing moved
        r = await client.post(f"/executions/{ex}/cancel", headers=AUTH)
        assert r.status_code == 409
        events = parse_sse((await client.get(f"/executions/{ex}/events")).text)
        assert events[-1]["type"] == "execution_finished" and events[-1]["status"] == "cancelled"


async def service_of(client, name: str, task_ids: set[str]) -> str:
    """A service whose one recipe is the groceries recipe's tasks ``task_ids``."""
    tasks = [t for t in (await client.get("/recipes/unpack_groceries")).json()["tasks"]
             if t["id"] in task_ids]
    r = await client.post("/sparql", headers=AUTH, data={"update": f"""
        PREFIX cassia: <http://cassia.dev/ont#>
        INSERT DATA {{ GRAPH <http://cassia.dev/graph/instances> {{
            <http://cassia.dev/data#{name}> a cassia:Service }} }}"""})
    assert r.status_code == 204, r.text
    r = await client.post("/recipes", headers=AUTH, json={
        "id": f"{name}_recipe", "label": name, "realizes": name, "tasks": tasks})
    assert r.status_code == 201, r.text
    return name


def still_needed(view: dict) -> set[str]:
    return {t["robot"] for t in view["tasks"].values() if t["state"] in ("pending", "running")}


async def test_executions_overlap_without_sharing_robots_or_objects(seeded_settings):
    # real time: the first execution (sugar: ~60 s) runs for the whole test
    async for client in _client(app_at(seeded_settings, 1)):
        sugar = await service_of(client, "store_sugar", {"0", "1"})
        tomato = await service_of(client, "store_tomato", {"4", "5", "6"})
        first = (await client.post(f"/services/{sugar}/requests", json={}, headers=AUTH)).json()
        busy = still_needed((await client.get(f"/executions/{first['execution']}")).json())
        assert busy  # nothing has finished yet
        r = await client.post(f"/services/{tomato}/requests", json={}, headers=AUTH)
        assert r.status_code == 201, r.text
        second = r.json()
        assert first["execution"] != second["execution"]
        # The second is planned around the first: its robots are not the ones still needed.
        assert second["excluded"] == {b: f"busy in execution {first['execution']}"
                                      for b in busy}
        assert not {x["id"] for x in second["problem"]["robots"]} & busy
        assert not {a["robot"] for a in second["schedule"]["assignments"]} & busy
        both = [(await client.get(f"/executions/{x['execution']}")).json()["status"]
                for x in (first, second)]
        assert both == ["running", "running"]
        listed = {e["id"] for e in (await client.get("/executions")).json()}
        assert {first["execution"], second["execution"]} <= listed
        # Stopping one leaves the other running.
        assert (await client.post(f"/executions/{first['execution']}/cancel",
                                  headers=AUTH)).status_code == 202
        await wait_for(client, first["execution"], lambda v: v["status"] == "cancelled")
        view = (await client.get(f"/executions/{second['execution']}")).json()
        assert view["status"] == "running"


async def test_a_request_for_objects_still_being_moved_is_refused_until_they_are_free(
        seeded_settings):
    async for client in _client(app_at(seeded_settings, 1)):
        first = await request(client)
        r = await client.post(f"/services/{SERVICE}/requests", json={}, headers=AUTH)
        assert r.status_code == 409 and r.json()["type"] == "/problems/busy"
        body = r.json()
        for obj in ("sugar", "coffee", "tomato", "pasta", "milk", "juice"):
            assert obj in body["detail"]
            assert {"loc": ["path", "id"],
                    "msg": f"{obj} is still to be moved by execution {first['execution']}"
                    } in body["errors"]
        assert len((await client.get("/executions")).json()) == 1  # nothing half-started
        await client.post(f"/executions/{first['execution']}/cancel", headers=AUTH)
        await wait_for(client, first["execution"], lambda v: v["status"] == "cancelled")
        assert (await client.post(f"/services/{SERVICE}/requests", json={},
                                  headers=AUTH)).status_code == 201


async def test_a_task_only_busy_robots_can_do_is_refused_with_who_is_busy(seeded_settings):
    async for client in _client(app_at(seeded_settings, 1)):
        # Only M0 reaches the left cupboard: sugar and coffee both need it.
        sugar = await service_of(client, "store_sugar", {"0", "1"})
        coffee = await service_of(client, "store_coffee", {"2", "3"})
        first = (await client.post(f"/services/{sugar}/requests", json={}, headers=AUTH)).json()
        r = await client.post(f"/services/{coffee}/requests", json={}, headers=AUTH)
        assert r.status_code == 409 and r.json()["type"] == "/problems/busy", r.text
        assert {"loc": ["path", "id"], "msg": f"M0 is busy in execution {first['execution']}"
                } in r.json()["errors"]


async def test_offers_say_who_is_busy_and_whether_a_request_would_be_refused(seeded_settings):
    async for client in _client(app_at(seeded_settings, 1)):
        sugar = await service_of(client, "store_sugar", {"0", "1"})
        coffee = await service_of(client, "store_coffee", {"2", "3"})
        tomato = await service_of(client, "store_tomato", {"4", "5", "6"})

        async def offers() -> dict[str, dict]:
            return {o["recipe"]: o for o in (await client.get("/services/offers")).json()}
        assert all(o["ready"] and not o["busy"] and not o["in_use"]
                   for o in (await offers()).values())
        first = (await client.post(f"/services/{sugar}/requests", json={}, headers=AUTH)).json()
        why = f"busy in execution {first['execution']}"
        now = await offers()
        # Only M0 reaches the left cupboard: coffee is offered but a request would be refused.
        assert now[f"{coffee}_recipe"]["possible"] and not now[f"{coffee}_recipe"]["ready"]
        assert now[f"{coffee}_recipe"]["busy"] == {"M0": why}
        # M1 can take the tomato from the box instead of M0: ready.
        assert now[f"{tomato}_recipe"]["ready"] and now[f"{tomato}_recipe"]["busy"] == {"M0": why}
        groceries = now["unpack_groceries"]
        assert groceries["in_use"] == {"sugar": first["execution"]} and not groceries["ready"]
        for service in (coffee, SERVICE):  # as the offers say: refused as busy
            r = await client.post(f"/services/{service}/requests", json={}, headers=AUTH)
            assert r.status_code == 409 and r.json()["type"] == "/problems/busy", service
        await client.post(f"/executions/{first['execution']}/cancel", headers=AUTH)
        await wait_for(client, first["execution"], lambda v: v["status"] == "cancelled")
        assert all(o["ready"] and not o["busy"] for o in (await offers()).values())


async def test_a_request_with_nothing_left_to_do_is_refused(seeded_settings):
    async for client in _client(app_at(seeded_settings, 3000)):
        sugar = await service_of(client, "store_sugar", {"0", "1"})
        first = (await client.post(f"/services/{sugar}/requests", json={}, headers=AUTH)).json()
        await wait_for(client, first["execution"], lambda v: v["status"] == "succeeded")
        assert (await client.get("/state")).json()["objects"]["sugar"]["surface"] == \
            "left_cupboard_lower"
        r = await client.post(f"/services/{sugar}/requests", json={}, headers=AUTH)
        assert r.status_code == 409 and r.json()["type"] == "/problems/nothing-to-do", r.text
        assert r.json()["errors"] == [{"loc": ["path", "id"],
                                       "msg": "sugar is already on left_cupboard_lower"}]
        assert len((await client.get("/executions")).json()) == 1  # nothing started
        # The whole groceries recipe still has work: the other five are in the box. Only
        # theirs is planned; the sugar's tasks are skipped, and what waited for them does not.
        r = await client.post(f"/services/{SERVICE}/requests", json={}, headers=AUTH)
        assert r.status_code == 201, r.text
        recipe = {t["id"]: t for t in (await client.get("/recipes/unpack_groceries")).json()["tasks"]}
        sugar_tasks = {i for i, t in recipe.items() if t.get("object") == "sugar"}
        assert r.json()["skipped"] == {i: "sugar is already on left_cupboard_lower"
                                       for i in sorted(sugar_tasks, key=int)}
        planned = {t["id"] for t in r.json()["problem"]["tasks"]}
        assert planned == set(recipe) - sugar_tasks
        assert {a["task"] for a in r.json()["schedule"]["assignments"]} == planned
        assert all(set(t["predecessors"]) <= planned for t in r.json()["problem"]["tasks"])
        # Put back in the box, the sugar can be stored again.
        await wait_for(client, r.json()["execution"], lambda v: v["status"] != "running")
        back = await client.post("/state/events", headers=AUTH, json={
            "entity": "sugar", "kind": "location", "value": "box", "relation": "inside"})
        assert back.status_code == 201, back.text
        r = await client.post(f"/services/{sugar}/requests", json={}, headers=AUTH)
        assert r.status_code == 201, r.text


async def test_requests_arriving_together_do_not_share_robots(seeded_settings):
    async for client in _client(app_at(seeded_settings, 1)):
        names = [await service_of(client, "store_sugar", {"0", "1"}),
                 await service_of(client, "store_tomato", {"4", "5", "6"})]
        answers: dict[str, object] = {}

        async def post(name: str) -> None:
            answers[name] = await client.post(f"/services/{name}/requests", json={},
                                              headers=AUTH)

        async with anyio.create_task_group() as tg:
            for name in names:
                tg.start_soon(post, name)
        started = [r.json() for r in answers.values() if r.status_code == 201]
        assert started and all(r.status_code in (201, 409) for r in answers.values())
        used = [{a["robot"] for a in x["schedule"]["assignments"]} for x in started]
        assert sum(map(len, used)) == len(set().union(*used))  # no robot in two executions


async def test_unknown_execution_is_404(seeded_settings):
    async for client in _client(app_at(seeded_settings, 1)):
        for path in ("/executions/nope", "/executions/nope/events"):
            r = await client.get(path)
            assert r.status_code == 404 and r.headers["content-type"] == "application/problem+json"
        assert (await client.post("/executions/nope/cancel", headers=AUTH)).status_code == 404


async def test_pybullet_execution_reports_what_the_simulator_measured(seeded_settings):
    pytest.importorskip("simulator.executor")
    settings = seeded_settings.model_copy(update={"executor": "pybullet",
                                                  "execution_time_scale": 1000})
    async for client in _client(create_app(settings)):
        record = await request(client)
        events = parse_sse((await client.get(
            f"/executions/{record['execution']}/events")).text)
        finished = [e for e in events if e["type"] == "task_finished"]
        assert {e["task"] for e in finished} == {a["task"] for a in record["schedule"]["assignments"]}
        assert {e["outcome"] for e in finished} <= {"succeeded", "failed"}
        view = (await client.get(f"/executions/{record['execution']}")).json()
        for e in finished:
            assert view["tasks"][e["task"]]["state"] == e["outcome"]
        all_ok = all(e["outcome"] == "succeeded" for e in finished)
        assert view["status"] == ("succeeded" if all_ok else "failed")
        assert events[-1]["type"] == "execution_finished"
        assert events[-1]["failed_tasks"] == sorted(e["task"] for e in finished
                                                    if e["outcome"] == "failed")
        # The knowledge base keeps the simulator's outcomes...
        kept = {t.split(".task_")[1]: o for t, _, o in await actions(client)}
        assert kept == {e["task"]: e["outcome"] for e in finished}
        # ...and where the simulator found each object after its last task.
        objects = {t["id"]: t.get("object") for t in record["problem"]["tasks"]}
        last_surface = {objects[e["task"]]: e["surface"] for e in finished if e.get("surface")}
        now = (await client.get("/state")).json()["objects"]
        for obj, surface in last_surface.items():
            assert now[obj]["surface"] == surface, obj


async def test_default_executor_runs_the_kitchen_in_physics_with_handovers(seeded_settings):
    """The default ("auto") simulates the kitchen's own service: every task succeeds in the
    pybullet kitchen and the paper's allocate-then-decompose hands task 9 over M1 -> M2."""
    pytest.importorskip("simulator.executor")
    settings = seeded_settings.model_copy(update={"executor": "auto",
                                                  "execution_time_scale": 1000})
    assert type(seeded_settings).model_fields["executor"].default == "auto"
    async for client in _client(create_app(settings)):
        record = await request(client)
        events = parse_sse((await client.get(
            f"/executions/{record['execution']}/events")).text)
        finished = [e for e in events if e["type"] == "task_finished"]
        assert len(finished) == len(record["schedule"]["assignments"])
        assert all(e["outcome"] == "succeeded" for e in finished)
        # each says how deep its item or arm went into the furniture (None: not at all)
        went = [e["penetration"] for e in finished if e["penetration"] is not None]
        assert all(pen["depth"] > 0.003 and pen["part"] for pen in went)
        handovers = {e["task"]: e["agents"] for e in events if e["type"] == "handover"}
        assert handovers.get("9") == ["M1", "M2"]
        # Who did it, as the execution and the episodic memory keep it: both agents, not
        # only the robot the schedule gave it to.
        view = (await client.get(f"/executions/{record['execution']}")).json()
        assert view["tasks"]["9"]["agents"] == ["M1", "M2"]
        assert all(view["tasks"][t].get("agents") in (None, agents)
                   for t, agents in handovers.items())
        kept: dict[str, set] = {}
        for task, who, _ in await actions(client):
            kept.setdefault(task.rpartition("_")[2], set()).add(who)
        assert kept["9"] == {"M1", "M2"}
        assert all(kept[t] == set(agents) for t, agents in handovers.items())
        assert all(len(kept[t]) == 1 for t in kept if t not in handovers)
        # measured, not replayed: some task ends before its planned finish
        planned = {a["task"]: a["finish"] for a in record["schedule"]["assignments"]}
        assert any(e["sim_time"] < planned[e["task"]] - 1.0 for e in finished)


async def test_only_what_is_left_is_simulated_among_the_items_put_away(seeded_settings):
    """The groceries put away but the sugar, new in the box: the default executor simulates
    the sugar's tasks alone, in a kitchen where the others stand on their shelves (not in
    the box), and none of them is knocked or recorded as moved."""
    pytest.importorskip("simulator.executor")
    settings = seeded_settings.model_copy(update={"executor": "auto",
                                                  "execution_time_scale": 1000})
    async for client in _client(create_app(settings)):
        tasks = (await client.get("/recipes/unpack_groceries")).json()["tasks"]
        final = {t["object"]: t["surface"] for t in tasks}  # listed in precedence order
        for obj, surface in {**final, "sugar": "box"}.items():
            r = await client.post("/state/events", headers=AUTH, json={
                "entity": obj, "kind": "location", "value": surface,
                "relation": "inside" if surface in ("box", "fridge") else "on"})
            assert r.status_code == 201, r.text
        before = (await client.get("/state")).json()["objects"]
        record = await request(client)
        assert {a["task"] for a in record["schedule"]["assignments"]} == \
            {t["id"] for t in tasks if t["object"] == "sugar"}
        events = parse_sse((await client.get(
            f"/executions/{record['execution']}/events")).text)
        assert events[-1]["type"] == "execution_finished", events[-1]
        assert events[-1]["status"] == "succeeded", events
        assert [e for e in events if e["type"] == "object_moved"]  # physics, not replayed
        assert not [e for e in events if e["type"] == "object_disturbed"]
        now = (await client.get("/state")).json()["objects"]
        assert now["sugar"]["surface"] == final["sugar"]
        assert {o: w["surface"] for o, w in now.items() if o != "sugar"} == \
            {o: w["surface"] for o, w in before.items() if o != "sugar"}


async def test_a_handover_never_borrows_a_robot_another_execution_still_needs():
    from server.executions import Execution, ExecutionRunner
    from server.sim_executor import not_borrowing_elsewhere

    runner = ExecutionRunner(kb=None, time_scale=1.0)
    for ident, robot, state in (("other", "M1", "pending"), ("done", "M0", "succeeded"),
                                ("mine", "CAPDI", "running")):
        runner.executions[ident] = Execution(
            id=ident, request="r", recipe="x", schedule={}, problem={"tasks": [{"id": "0"}]},
            tasks={"0": {"robot": robot, "state": state}})
    offered = []
    policy = not_borrowing_elsewhere(lambda t, w, c, free, k: offered.append(free), runner,
                                     "mine")
    policy({}, [], "M2", ["M0", "M1", "CAPDI"], None)
    assert offered == [["M0", "CAPDI"]]  # M1 is still needed by "other"; CAPDI is ours
    runner.executions["other"].status = "cancelled"
    policy({}, [], "M2", ["M0", "M1", "CAPDI"], None)
    assert offered[-1] == ["M0", "M1", "CAPDI"]


def test_auto_replays_what_the_kitchen_cannot_simulate():
    import planner
    from server.sim_executor import simulable

    problem = planner.load_scenario("kitchen-sim1").to_dict()
    assert simulable(problem, "kitchen-sim1")
    melon = {**problem, "tasks": [{**t, "object": "melon"} if t["id"] == "0" else t
                                  for t in problem["tasks"]]}
    assert not simulable(melon, "kitchen-sim1")
    stranger = {**problem, "robots": problem["robots"] + [{**problem["robots"][0], "id": "R9"}]}
    assert not simulable(stranger, "kitchen-sim1")
    assert not simulable(problem, "kitchen-sim2")  # M1 is not in that kitchen


async def test_request_status_follows_its_execution(seeded_settings):
    async for client in _client(app_at(seeded_settings, 1000)):
        record = await request(client)
        assert record["status"] == "executing"
        await wait_for(client, record["execution"], lambda v: v["status"] == "succeeded")
        again = (await client.get(f"/requests/{record['id']}")).json()
        assert again["status"] == "succeeded" and again["execution"] == record["execution"]
