"""The execution side as an adversarial user meets it, in-process on the seeded kitchen: actors
taken offline while an execution runs, its recipe deleted meanwhile, a cancel while an object
is put down between two agents (the pybullet kitchen), a request planned while the reasoner
runs; and what the execution, the state and SPARQL say afterwards."""
from __future__ import annotations

import anyio
import pytest

from server.app import create_app
from test_server_executions import actions, parse_sse, wait_for
from test_server_support import (AUTH, _client, anyio_backend, seeded_settings,  # noqa: F401
                                 seeded_template)

pytestmark = pytest.mark.anyio
SERVICE = "unpack_groceries_service"
LEFT_IN_BOX = ("sugar", "tomato")  # the rest is put away already: a short schedule


async def put(client, obj: str, surface: str) -> None:
    r = await client.post("/state/events", headers=AUTH, json={
        "entity": obj, "kind": "location", "value": surface,
        "relation": "inside" if surface in ("box", "fridge") else "on"})
    assert r.status_code == 201, r.text


async def set_available(client, actor: str, available: bool) -> None:
    r = await client.post("/state/events", headers=AUTH, json={
        "entity": actor, "kind": "availability", "value": available})
    assert r.status_code == 201, r.text


async def only_sugar_and_tomato_left(client) -> list[dict]:
    """The recipe's tasks; every grocery on its final place but sugar and tomato, in the box."""
    tasks = (await client.get("/recipes/unpack_groceries")).json()["tasks"]
    final = {t["object"]: t["surface"] for t in tasks}  # listed in precedence order
    for obj, surface in final.items():
        await put(client, obj, "box" if obj in LEFT_IN_BOX else surface)
    return tasks


async def test_an_actor_taken_offline_does_no_more_of_the_execution(seeded_settings):
    """The robot running a task goes offline: the task fails as it ends (not known to be done)
    and so do the tasks after it; the robot with tasks still pending goes offline: they fail
    without being done, and so do the ones after them. They used to go on, performed by an
    actor the state called unavailable, and the objects moved on in the knowledge base."""
    settings = seeded_settings.model_copy(update={"execution_time_scale": 6})
    async for client in _client(create_app(settings)):
        tasks = {t["id"]: t for t in await only_sugar_and_tomato_left(client)}
        before = (await client.get("/state")).json()["objects"]
        r = await client.post(f"/services/{SERVICE}/requests", headers=AUTH, json={})
        assert r.status_code == 201, r.text
        record = r.json()
        ex = record["execution"]
        robot = {a["task"]: a["robot"] for a in record["schedule"]["assignments"]}
        planned = set(robot)
        assert planned == {t for t, d in tasks.items() if d["object"] in LEFT_IN_BOX}
        at_once = {t for t, p in (await client.get(f"/executions/{ex}")).json()["tasks"].items()
                   if p["planned_start"] == 0}
        await wait_for(client, ex, lambda v: all(v["tasks"][t]["state"] == "running"
                                                 for t in at_once))
        running = min(at_once, key=int)
        # a robot whose tasks are all still ahead
        later = next(robot[t] for t in sorted(planned, key=int)
                     if not {u for u in at_once if robot[u] == robot[t]})
        await set_available(client, robot[running], False)
        await set_available(client, later, False)
        now = (await client.get(f"/executions/{ex}")).json()["tasks"]
        assert now[running]["state"] == "running", "the offline events came too late"
        assert all(p["state"] == "pending" for p in now.values() if p["robot"] == later)

        view = await wait_for(client, ex, lambda v: v["status"] != "running", 60)
        states = {t: p["state"] for t, p in view["tasks"].items()}
        events = parse_sse((await client.get(f"/executions/{ex}/events")).text)
        errors = {e["task"]: e.get("error", "") for e in events if e["type"] == "task_finished"}
        # What must have failed: the running task, the later robot's tasks, what follows them.
        failed = {running} | {t for t in planned if robot[t] == later}
        grew = True
        while grew:
            after = {t for t in planned
                     if set(tasks[t].get("predecessors", [])) & failed} - failed
            failed |= after
            grew = bool(after)
        assert view["status"] == "failed"
        assert {t for t, s in states.items() if s == "failed"} == failed
        assert {t for t, s in states.items() if s == "succeeded"} == planned - failed
        assert planned - failed, "something independent of the offline robots still ran"
        assert errors[running] == f"{robot[running]} went offline while it ran"
        for t in failed - {running}:
            assert errors[t] == (f"{later} is offline" if robot[t] == later
                                 and not set(tasks[t].get("predecessors", [])) & failed
                                 else f"task {min(set(tasks[t]['predecessors']) & failed)} "
                                      "before it was not done"), t
        assert events[-1]["failed_tasks"] == sorted(failed)
        # The knowledge base agrees with the execution: an object whose tasks failed is
        # where its last task done left it (the box if none), and SPARQL keeps each outcome.
        where = (await client.get("/state")).json()["objects"]
        for obj in LEFT_IN_BOX:
            done = [t for t in sorted(planned, key=int)
                    if tasks[t]["object"] == obj and states[t] == "succeeded"]
            expected = tasks[done[-1]]["surface"] if done else before[obj]["surface"]
            assert where[obj]["surface"] == expected, obj
        kept = {t.rsplit("_", 1)[1]: o for t, _, o in await actions(client)}
        assert kept == states

        # Back online: nothing is held any more, and a new request plans what is really left.
        await set_available(client, robot[running], True)
        await set_available(client, later, True)
        offer = next(o for o in (await client.get("/services/offers")).json()
                     if o["recipe"] == "unpack_groceries")
        assert offer["busy"] == {} and offer["in_use"] == {} and offer["ready"], offer
        r = await client.post(f"/services/{SERVICE}/requests", headers=AUTH, json={})
        assert r.status_code == 201, r.text
        again = {a["task"] for a in r.json()["schedule"]["assignments"]}
        undone = {tasks[t]["object"] for t in failed}
        assert again == {t for t, d in tasks.items() if d["object"] in undone}
        r = await client.post(f"/executions/{r.json()['execution']}/cancel", headers=AUTH)
        assert r.status_code == 202


async def test_a_handover_never_goes_to_an_actor_taken_offline(seeded_settings):
    """The simulated kitchen's handover policy is offered no agent the state has offline."""
    from server.sim_executor import not_borrowing_elsewhere

    app = create_app(seeded_settings)
    async for client in _client(app):
        runner = app.state.executions
        offered = []
        policy = not_borrowing_elsewhere(lambda t, w, c, free, k: offered.append(free), runner,
                                         "mine")
        await anyio.to_thread.run_sync(policy, {}, [], "M2", ["M0", "CAPDI"], None)
        await set_available(client, "CAPDI", False)
        await anyio.to_thread.run_sync(policy, {}, [], "M2", ["M0", "CAPDI"], None)
        assert offered == [["M0", "CAPDI"], ["M0"]]


def test_reasoning_leaves_how_other_threads_read_numbers_alone(monkeypatch):
    """owlrl's closure swapped rdflib's process-wide lexical conversions while it ran (its
    "improved datatypes": xsd:double read as Decimal): a service request planned during the
    background reasoning run read its tasks' durations as Decimal('30.0') and was refused
    409 not-plannable ("a number of seconds"). Every literal made while the closure adds its
    triples must read as the rest of the process reads it."""
    import rdflib
    from rdflib import RDF, RDFS, XSD, Literal

    from ontology import reasoning

    read = []
    add = rdflib.Graph.add

    def reading_a_duration(self, triple):
        read.append(Literal("30.0", datatype=XSD.double).value)
        return add(self, triple)

    ex = rdflib.Namespace("http://example.org/audit#")
    base = rdflib.Graph()
    base.add((ex.Robot, RDFS.subClassOf, ex.Actor))
    base.add((ex.M0, RDF.type, ex.Robot))
    base.add((ex.task, ex.duration, Literal(30.0, datatype=XSD.double)))
    monkeypatch.setattr(rdflib.Graph, "add", reading_a_duration)
    closed = reasoning._closure(base)
    assert (ex.M0, RDF.type, ex.Actor) in closed  # the closure did run and add triples
    assert read and all(type(v) is float and v == 30.0 for v in read), set(map(type, read))


async def test_an_execution_whose_recipe_is_deleted_ends_whole(seeded_settings, caplog):
    """The recipe's tasks deleted while its execution runs (REST refuses that, 409; SPARQL
    Update can): the first task to end cannot be kept (its task is gone), and the execution
    fails, saying why. Its tasks used to stay running and pending in an execution shown
    failed, with a traceback in the service's log."""
    settings = seeded_settings.model_copy(update={"execution_time_scale": 6})
    async for client in _client(create_app(settings)):
        r = await client.post(f"/services/{SERVICE}/requests", headers=AUTH, json={})
        assert r.status_code == 201, r.text
        ex = r.json()["execution"]
        await wait_for(client, ex, lambda v: any(p["state"] == "running"
                                                 for p in v["tasks"].values()))
        r = await client.delete("/recipes/unpack_groceries", headers=AUTH)
        assert r.status_code == 409, r.text
        assert r.json()["errors"][0]["msg"] == f"in use by execution {ex}"
        # the recipe's steps, every triple of them and about them
        graph, has_step = "<http://cassia.dev/graph/instances>", "<http://cassia.dev/ont#hasStep>"
        r = await client.post("/sparql", headers={**AUTH, "Content-Type": "application/"
                                                  "sparql-update"}, content=(
            f"DELETE {{ GRAPH {graph} {{ ?t ?p ?o . ?x ?q ?t }} }} WHERE {{ GRAPH {graph} "
            f"{{ ?r {has_step} ?t . {{ ?t ?p ?o }} UNION {{ ?x ?q ?t }} }} }}"))
        assert r.status_code == 204, r.text
        view = await wait_for(client, ex, lambda v: v["status"] != "running", 60)
        assert view["status"] == "failed"
        states = {p["state"] for p in view["tasks"].values()}
        # none left running or pending; a task may have ended before the delete landed
        # (on a slow machine), and it stays succeeded
        assert states <= {"succeeded", "aborted", "cancelled"} and "cancelled" in states, \
            states
        events = parse_sse((await client.get(f"/executions/{ex}/events")).text)
        assert events[-1]["type"] == "execution_finished"
        assert events[-1]["reason"] == "KnowledgeError"
        assert "unpack_groceries.task_" in events[-1]["detail"], events[-1]
        listed = {e["id"]: e["status"] for e in (await client.get("/executions")).json()}
        assert listed == {ex: "failed"}
        r = await client.post(f"/executions/{ex}/cancel", headers=AUTH)
        assert r.status_code == 409
    assert not [r for r in caplog.records if r.name == "server.executions"
                and r.levelname == "ERROR"], caplog.text


async def test_a_cancel_keeps_an_object_put_down_mid_task_where_it_was_put(seeded_settings):
    """The simulated kitchen: a task's object let go of on the table (by one agent, for the
    next to take it over) when the execution is cancelled is on the table in the knowledge
    base too, as the events say; it used to stay in the box there. A new request plans from
    there: the tomato, part-way, keeps its tasks."""
    pytest.importorskip("simulator.executor")
    settings = seeded_settings.model_copy(update={"executor": "auto",
                                                  "execution_time_scale": 1})
    app = create_app(settings)
    async for client in _client(app):
        before = (await client.get("/state")).json()["objects"]
        r = await client.post(f"/services/{SERVICE}/requests", headers=AUTH, json={})
        assert r.status_code == 201, r.text
        record = r.json()
        ex = record["execution"]
        moves = {t["id"]: t.get("object") for t in record["problem"]["tasks"]}
        # the live stream's events (httpx's in-process transport answers a stream only whole)
        events = app.state.executions.executions[ex].events
        with anyio.fail_after(120):
            while not [e for e in events if e["type"] == "object_moved"]:
                await anyio.sleep(0.02)
        put = next(e for e in events if e["type"] == "object_moved")
        r = await client.post(f"/executions/{ex}/cancel", headers=AUTH)
        assert r.status_code == 202
        view = await wait_for(client, ex, lambda v: v["status"] != "running", 60)
        obj = put["object"]
        task = next(t for t, p in view["tasks"].items() if moves[t] == obj
                    and p["state"] != "cancelled")
        assert view["tasks"][task]["state"] == "aborted", "the task ended before the cancel"
        where = (await client.get("/state")).json()["objects"]
        assert before[obj] == {"relation": "inside", "surface": "box"}
        # between two agents, items go down on the table
        assert where[obj] == {"relation": "on", "surface": "table"}, obj
        assert put["surface"] == "table"  # and the event says so
        kept = {t.rsplit("_", 1)[1]: o for t, _, o in await actions(client)}
        assert kept[task] == "aborted"
        r = await client.post(f"/services/{SERVICE}/requests", headers=AUTH, json={})
        assert r.status_code == 201, r.text
        assert {t for t, o in moves.items() if o == obj} <= \
            {a["task"] for a in r.json()["schedule"]["assignments"]}
        r = await client.post(f"/executions/{r.json()['execution']}/cancel", headers=AUTH)
        assert r.status_code == 202


async def test_what_a_running_execution_needs_cannot_be_deleted(seeded_settings):
    """DELETE of the recipe or of a robot a running execution still needs is 409 naming the
    execution (it used to be 204, and the execution then failed half-way); once the
    execution has ended, the robot can go."""
    settings = seeded_settings.model_copy(update={"execution_time_scale": 1})
    async for client in _client(create_app(settings)):
        r = await client.post(f"/services/{SERVICE}/requests", headers=AUTH, json={})
        assert r.status_code == 201, r.text
        ex = r.json()["execution"]
        last = max(r.json()["schedule"]["assignments"], key=lambda a: a["start"])["robot"]
        for path in ("/recipes/unpack_groceries", f"/actors/{last}"):
            r = await client.delete(path, headers=AUTH)
            assert r.status_code == 409, (path, r.text)
            assert r.json()["errors"] == [{"loc": ["path", "id"],
                                           "msg": f"in use by execution {ex}"}], r.text
        assert (await client.get(f"/actors/{last}")).status_code == 200
        r = await client.post(f"/executions/{ex}/cancel", headers=AUTH)
        assert r.status_code == 202, r.text
        await wait_for(client, ex, lambda v: v["status"] == "cancelled", 60)
        assert (await client.delete(f"/actors/{last}", headers=AUTH)).status_code == 204
