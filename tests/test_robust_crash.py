"""Nothing is lost when the service is killed (``kill -9``, so no shutdown code runs): service
requests and executions come back after a restart with their schedule, progress and events;
an execution that was running shows as ``interrupted``; the knowledge base opens cleanly with
each object at its old or its new place, per finished task; and an object created by a REST
write that was under way when the process died exists whole or not at all."""
from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
import time

import httpx
import pytest

from server.knowledge import KB_FILE
from service_process import uvicorn_factory_command
from test_robust_support import (AUTH, TOKEN, Service,  # noqa: F401
                                 robust_seeded_kb, seeded_data_dir)

SERVICE = "unpack_groceries_service"
OBJECT_FIELDS = {"type": "Item", "label": "crash test tin", "mass": 0.4, "width": 0.07,
                 "depth": 0.07, "height": 0.11}
# Generous bounds, never a measure of speed: with 14 busy processes on 2 cores the simulated
# kitchen took 50 s to finish its first task (5-13 s with 2), close to the 60 s this used to wait.
WAIT_S = 300.0
HTTP_S = 60.0


def poll(fn, limit_s: float = WAIT_S, every_s: float = 0.05):
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        value = fn()
        if value:
            return value
        time.sleep(every_s)
    raise AssertionError(f"not within {limit_s} s")


def integrity(path) -> str:
    db = sqlite3.connect(path)
    try:
        return db.execute("PRAGMA integrity_check").fetchone()[0]
    finally:
        db.close()


def test_execution_survives_kill_9_as_interrupted(tmp_path, robust_seeded_kb):  # noqa: F811
    data = seeded_data_dir(tmp_path, robust_seeded_kb)
    # ~3 simulated minutes at 15x: the kitchen schedule runs ~12 s, time to kill it mid-run.
    svc = Service(data, tmp_path / "service.log", CASSIA_EXECUTION_TIME_SCALE="15").start()
    try:
        before = httpx.get(f"{svc.url}/state", timeout=HTTP_S).json()["objects"]
        r = httpx.post(f"{svc.url}/services/{SERVICE}/requests", json={"method": "auction"},
                       headers=AUTH, timeout=HTTP_S)
        assert r.status_code == 201, r.text
        request = r.json()
        ident = request["execution"]
        # Kill it once a task has finished and before the whole schedule has.
        def one_task_done():
            view = httpx.get(f"{svc.url}/executions/{ident}", timeout=HTTP_S).json()
            done = any(t["state"] == "succeeded" for t in view["tasks"].values())
            return view if done else None

        seen = poll(one_task_done)
        assert seen["status"] == "running", seen["status"]
    finally:
        svc.kill()

    assert integrity(data / KB_FILE) == "ok"
    svc.start()
    try:
        record = httpx.get(f"{svc.url}/executions/{ident}", timeout=HTTP_S).json()
        assert record["status"] == "interrupted"
        assert record["schedule"] == request["schedule"]
        states = {t: p["state"] for t, p in record["tasks"].items()}
        finished = {t for t, s in states.items() if s == "succeeded"}
        assert finished and finished != set(states)  # killed mid-run
        assert set(states.values()) <= {"succeeded", "interrupted", "cancelled"}
        listed = httpx.get(f"{svc.url}/executions", timeout=HTTP_S).json()
        assert [e["id"] for e in listed] == [ident]
        saved = httpx.get(f"{svc.url}/requests/{request['id']}", timeout=HTTP_S).json()
        assert saved["execution"] == ident

        # Its event stream is the saved one, ended by the interruption.
        text = httpx.get(f"{svc.url}/executions/{ident}/events", timeout=HTTP_S).text
        kinds = [line[7:].strip() for line in text.splitlines() if line.startswith("event:")]
        assert kinds[0] == "execution_started" and kinds[-1] == "execution_finished"
        assert kinds.count("task_finished") >= len(finished)
        data = [json.loads(line[5:]) for line in text.splitlines() if line.startswith("data:")]
        assert data[-1]["status"] == "interrupted"

        # A finished task's object is at its new place; any other object at its old or new.
        tasks = {t["id"]: t for t in request["problem"]["tasks"]}
        now = httpx.get(f"{svc.url}/state", timeout=HTTP_S).json()["objects"]
        moved_by = {}
        for task in sorted(finished, key=lambda t: record["tasks"][t]["planned_finish"]):
            if tasks[task].get("object"):
                moved_by[tasks[task]["object"]] = tasks[task]["surface"]
        for obj, surface in moved_by.items():
            assert now[obj]["surface"] == surface, obj
        for task in tasks.values():
            obj = task.get("object")
            if obj and obj not in moved_by:
                assert now[obj]["surface"] in (before[obj]["surface"], task["surface"]), obj

        # A cancel of the interrupted execution is refused: it has ended.
        r = httpx.post(f"{svc.url}/executions/{ident}/cancel", headers=AUTH, timeout=HTTP_S)
        assert r.status_code == 409 and r.json()["errors"][0]["loc"] == ["path", "id"]
    finally:
        svc.stop()


WRITER = """
import sys, httpx
url, token, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
fields = {fields!r}
with httpx.Client(headers={{"Authorization": f"Bearer {{token}}"}}, timeout=60) as c:
    for i in range(n):
        try:
            r = c.post(f"{{url}}/objects", json={{"id": f"crash_obj_{{i}}", **fields}})
        except httpx.TransportError:
            break
        if r.status_code != 201:
            sys.exit(f"{{r.status_code}} {{r.text}}")
        print(i, flush=True)
"""


def test_objects_written_during_kill_9_exist_whole_or_not_at_all(tmp_path,
                                                                   robust_seeded_kb):  # noqa: F811
    data = seeded_data_dir(tmp_path, robust_seeded_kb)
    svc = Service(data, tmp_path / "service.log").start()
    writer = subprocess.Popen([sys.executable, "-c", WRITER.format(fields=OBJECT_FIELDS),
                               svc.url, TOKEN, "400"], stdout=subprocess.PIPE, text=True)
    try:
        # Let a few creations land, then kill the server while the writer is mid-loop.
        for _ in range(5):
            assert writer.stdout.readline(), "the writer stopped early"
    finally:
        svc.kill()
    writer.wait(timeout=30)
    assert writer.returncode == 0

    assert integrity(data / KB_FILE) == "ok"
    svc.start()
    try:
        ours = [o for o in httpx.get(f"{svc.url}/objects", timeout=HTTP_S).json()
                if o["id"].startswith("crash_obj_")]
        assert len(ours) >= 5
        for obj in ours:  # whole: every field as written
            assert {k: obj[k] for k in OBJECT_FIELDS} == OBJECT_FIELDS, obj
        # Created in order: the survivors are a prefix 0..k-1 (none half-created in between),
        # and the next id, if its write was cut, is absent and can be created afresh.
        numbers = sorted(int(o["id"].rsplit("_", 1)[1]) for o in ours)
        assert numbers == list(range(len(numbers)))
        nxt = f"crash_obj_{len(numbers)}"
        assert httpx.get(f"{svc.url}/objects/{nxt}", timeout=HTTP_S).status_code == 404
        r = httpx.post(f"{svc.url}/objects", json={"id": nxt, **OBJECT_FIELDS}, headers=AUTH,
                       timeout=HTTP_S)
        assert r.status_code == 201, r.text
    finally:
        svc.stop()


def test_a_second_service_on_the_same_data_dir_is_refused(tmp_path,
                                                          robust_seeded_kb):  # noqa: F811
    # A second service used to start: it restored the first one's running execution as
    # "interrupted" into the shared records, and the two listed different executions.
    data = seeded_data_dir(tmp_path, robust_seeded_kb)
    # Real time: still running however long the second start takes on a loaded machine.
    first = Service(data, tmp_path / "first.log", CASSIA_EXECUTION_TIME_SCALE="1").start()
    second = Service(data, tmp_path / "second.log")
    try:
        r = httpx.post(f"{first.url}/services/{SERVICE}/requests", json={}, headers=AUTH,
                       timeout=HTTP_S)
        assert r.status_code == 201, r.text
        ident = r.json()["execution"]
        with pytest.raises(RuntimeError, match="already using the data directory"):
            second.start()
        view = httpx.get(f"{first.url}/executions/{ident}", timeout=HTTP_S).json()
        assert view["status"] == "running"
        db = sqlite3.connect(data / "records.sqlite3")
        try:
            (doc,) = db.execute("SELECT doc FROM records WHERE kind = 'execution'").fetchone()
        finally:
            db.close()
        assert json.loads(doc)["status"] == "running"  # not marked interrupted by the other
    finally:
        first.kill()
        second.stop()  # in case it started after all
    second.start()  # kill -9 released the data directory: no manual repair
    try:
        view = httpx.get(f"{second.url}/executions/{ident}", timeout=HTTP_S).json()
        assert view["status"] == "interrupted"
    finally:
        second.stop()


PAUSED_APP = """
import time
from ontology import state
from server.app import create_app

record_event = state.record_event
moves = []

def paused(kb, entity, kind, *args, **kwargs):  # between a task's action and its object's move
    if kind == "location":
        moves.append(entity)
        if len(moves) == 2:  # the first finished task is written whole, the second paused
            print("PAUSED", entity, flush=True)
            time.sleep(60)
    return record_event(kb, entity, kind, *args, **kwargs)

state.record_event = paused

def app():
    return create_app()
"""


def test_a_finished_task_is_kept_whole_or_not_at_all(tmp_path, robust_seeded_kb):  # noqa: F811
    # A finished task was written as two transactions, its action then its object's new
    # place: killed in between, the episodic memory said the task succeeded (SPARQL) while
    # the object had not moved and the execution showed the task interrupted (REST).
    data = seeded_data_dir(tmp_path, robust_seeded_kb)
    (tmp_path / "paused_app.py").write_text(PAUSED_APP)
    svc = Service(data, tmp_path / "service.log", CASSIA_EXECUTION_TIME_SCALE="50",
                  CASSIA_EXECUTOR="replay", PYTHONPATH=str(tmp_path))
    svc.command = uvicorn_factory_command("paused_app:app")
    svc.start()
    try:
        r = httpx.post(f"{svc.url}/services/{SERVICE}/requests", json={}, headers=AUTH,
                       timeout=HTTP_S)
        assert r.status_code == 201, r.text
        ident = r.json()["execution"]
        poll(lambda: "PAUSED" in svc.log())
    finally:
        svc.kill()
    svc.command = Service(data, tmp_path / "service.log").command  # the plain app again
    svc.start()
    try:
        record = httpx.get(f"{svc.url}/executions/{ident}", timeout=HTTP_S).json()
        assert record["status"] == "interrupted"
        query = ("PREFIX c: <http://cassia.dev/ont#> SELECT ?t WHERE "
                 "{ ?a a c:ExecutedAction ; c:executesTask ?t }")
        rows = httpx.get(f"{svc.url}/sparql", params={"query": query},
                         headers={"Accept": "application/sparql-results+json"},
                         timeout=HTTP_S).json()
        done = {b["t"]["value"].rsplit("task_", 1)[1] for b in rows["results"]["bindings"]}
        shown = {t for t, p in record["tasks"].items() if p["state"] == "succeeded"}
        assert len(shown) == 1 and done == shown  # the knowledge base and the record agree
    finally:
        svc.stop()


def test_a_graph_put_during_kill_9_lands_whole_or_not_at_all(tmp_path,
                                                            robust_seeded_kb):  # noqa: F811
    import threading

    data = seeded_data_dir(tmp_path, robust_seeded_kb)
    svc = Service(data, tmp_path / "service.log").start()
    url, graph = f"{svc.url}/graph-store", {"graph": "http://cassia.dev/graph/history"}
    headers = {**AUTH, "Content-Type": "application/n-triples"}

    def body(tag: str, n: int) -> str:
        return "".join(f'<http://example.org/{tag}{i}> <http://example.org/p> "{i}" .\n'
                       for i in range(n))

    def put_big() -> None:
        try:  # the server dies under it
            httpx.put(url, params=graph, content=body("new", 40_000), headers=headers,
                      timeout=HTTP_S)
        except httpx.TransportError:
            pass

    try:
        r = httpx.put(url, params=graph, content=body("old", 2_000), headers=headers,
                      timeout=HTTP_S)
        assert r.status_code == 204, r.text
        big = threading.Thread(target=put_big, daemon=True)
        big.start()
        time.sleep(1.0)  # the 40,000-triple PUT takes seconds: killed on its way somewhere
    finally:
        svc.kill()
    big.join(HTTP_S)
    assert integrity(data / KB_FILE) == "ok"
    svc.start()  # on a port of its own
    try:
        text = httpx.get(f"{svc.url}/graph-store", params=graph,
                         headers={"Accept": "application/n-triples"}, timeout=HTTP_S).text
        subjects = {line.split()[0] for line in text.splitlines()
                    if line.startswith("<http://example.org/")}  # not the graph's declaration
        # one graph or the other, whole
        assert subjects in ({f"<http://example.org/old{i}>" for i in range(2_000)},
                            {f"<http://example.org/new{i}>" for i in range(40_000)})
    finally:
        svc.stop()
