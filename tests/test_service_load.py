"""The service stays responsive under heavy work: what heavy requests leave behind them, and
where CPU-bound work runs. No timing asserts: each test checks the mechanism (what is still
running when the clients have their answers; which process planned)."""
from __future__ import annotations

import os
import threading

import anyio
import numpy as np
import pytest

import planner
from planner.generate import random_problem
from server.app import create_app
from server.suitability_cache import LAYERS, MapKey, MapSet, SuitabilityMaps
from test_server_support import AUTH, EX, _client, anyio_backend, make_settings, open_unseeded

__all__ = ["anyio_backend"]
pytestmark = pytest.mark.anyio

HEAVY = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l }"


async def test_heavy_queries_answered_503_leave_no_query_running(tmp_path):
    """Four heavy queries at once are all answered 503, and then none of them is still
    evaluating or queued on the knowledge base. Each query used to queue on the knowledge
    base's lock in a thread of its own and, once abandoned at its time limit, still ran its
    whole time limit later under that lock: four of them held every REST read up for four
    time limits (40 s with the default 10 s). The wait for the lock before the query (the
    freshness check's) counts too."""
    limit = 2.0
    app = create_app(make_settings(tmp_path, sparql_timeout_s=limit), open_kb=open_unseeded)
    async for client in _client(app):
        triples = " ".join(f'<{EX}n{i}> <{EX}p> "{i}" .' for i in range(200))
        inserted = await client.post("/sparql", headers=AUTH,
                                     data={"update": f"INSERT DATA {{ {triples} }}"})
        kb = app.state.kb
        real_query, guard = kb.query, threading.Lock()
        running = {"now": 0, "calls": 0}
        budgets = []  # the time limit each evaluation was given

        def counted(*args, **kwargs):
            with guard:
                running["now"] += 1
                running["calls"] += 1
                budgets.append(kwargs["timeout_s"])
            try:
                return real_query(*args, **kwargs)
            finally:
                with guard:
                    running["now"] -= 1

        kb.query = counted
        # As with automatic reasoning on: the freshness check reads the store's revisions,
        # under the lock a running query holds.
        kb.wait_fresh = lambda: kb.revisions() and None
        answers = []

        async def heavy() -> None:
            answers.append(await client.get("/sparql", params={"query": HEAVY}, timeout=60))

        with anyio.fail_after(60):
            async with anyio.create_task_group() as tg:
                tg.start_soon(heavy)
                while running["now"] == 0:  # the first one is evaluating
                    await anyio.sleep(0.01)
                for _ in range(3):
                    tg.start_soon(heavy)
        left_running = running["now"]  # at the moment every client had its answer
    assert inserted.status_code == 204, inserted.text
    assert [a.status_code for a in answers] == [503] * 4, [a.text for a in answers]
    assert running["calls"] >= 1  # the heavy query did reach the knowledge base
    assert left_running == 0, (f"{left_running} heavy queries still evaluating or queued on "
                               "the knowledge base after every client had its answer")
    # The three sent while the first held the knowledge base waited within their own time
    # limits, which were all but used up by then: together the evaluations got about one
    # time limit, not one each (they used to get one each, one after another).
    assert sum(budgets) < 1.5 * limit, budgets


async def test_bare_plans_are_planned_in_a_worker_process(tmp_path, monkeypatch):
    """``POST /plans`` plans in another process: the planner is CPU-bound Python, and in a
    thread of the service it starved the service's other threads (reads took seconds). The
    planner in this process is replaced by one that fails the test; the answer must still be
    the real planner's schedule."""
    problem = random_problem(30, 4, seed=7)
    expected = planner.plan(planner.Problem.from_dict(problem), planner.DEFAULT_METHOD,
                            bid_rule=planner.DEFAULT_BID_RULE).to_dict()
    in_service = []

    def planned_here(*args, **kwargs):
        in_service.append(threading.get_ident())
        raise AssertionError("planned in the service's own process")

    monkeypatch.setattr(planner, "plan", planned_here)
    app = create_app(make_settings(tmp_path), open_kb=open_unseeded)
    async for client in _client(app):
        with anyio.fail_after(60):
            r = await client.post("/plans", json=problem, timeout=60)
            invalid = await client.post("/plans", json={**problem, "tasks": "nope"}, timeout=60)
    assert in_service == []
    assert r.status_code == 200, r.text
    assert r.json() == expected
    # A refusal still names the field, from the worker process.
    assert invalid.status_code == 422, invalid.text
    assert invalid.json()["errors"][0]["loc"][:2] == ["body", "tasks"]


def _pid_build(key: MapKey, on_stage=lambda i: None) -> MapSet:
    """A 2x2x2 map set whose origin's x is the id of the process that built it."""
    on_stage(2)
    layer = {name: np.full((2, 2, 2), 0.5, np.float32) for name in LAYERS if name != "reached"}
    layer["reached"] = np.ones((2, 2, 2), bool)
    return MapSet(key, (0.0, 0.0, 0.0), key.resolution, (2, 2, 2), (float(os.getpid()), 0, 0),
                  np.zeros((2, 2, 2), bool), {"A": layer})


async def test_suitability_maps_are_built_in_another_process(tmp_path):
    """A map set is built (and saved) in a process of its own: a build is seconds to minutes
    of CPU-bound Python, and in a thread of the service it starved the service's other
    threads (reads took seconds meanwhile)."""
    maps = SuitabilityMaps(tmp_path, build=_pid_build, version="v")
    key = MapKey("kitchen-sim1", "pasta", 0.05)
    with anyio.fail_after(60):
        got = await maps.get(key, wait_s=60)
    assert isinstance(got, MapSet), got
    assert maps.builds_started == 1
    assert got.origin[0] != os.getpid()
    assert MapKey("kitchen-sim1", "pasta", 0.05) in maps.on_disk()  # saved there, read here


def _children(pid: int) -> set[int]:
    """The processes whose parent is ``pid`` now (Linux /proc)."""
    out = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue  # gone meanwhile
            if ppid == pid:
                out.add(int(entry))
    return out


def test_plan_workers_go_with_a_service_killed_by_kill_9(tmp_path):
    """A service killed by kill -9 cannot stop its planner pool: its idle worker processes
    used to wait for work for ever, one more pair per crash. They now notice and exit."""
    import httpx
    from planner.scenario import scenario_dict
    from service_process import ServiceProcess, cassia_serve_command

    data = tmp_path / "data"
    svc = ServiceProcess(data, tmp_path / "serve.log", command=cassia_serve_command(data),
                         env={"CASSIA_EXECUTOR": "replay"})
    svc.start()
    try:
        before = _children(svc.proc.pid)
        r = httpx.post(f"{svc.url}/plans", json=scenario_dict("kitchen-sim1"), timeout=120)
        assert r.status_code == 200, r.text
        workers = _children(svc.proc.pid) - before
        assert workers, "the plan ran in no worker process"
    finally:
        svc.kill()
    import time
    deadline = time.monotonic() + 60  # a bound: they look every second
    alive = workers
    while alive and time.monotonic() < deadline:
        alive = {p for p in workers if _state(p) not in ("gone", "Z")}
        time.sleep(0.2)
    assert not alive, f"worker processes {sorted(alive)} outlived the killed service"


def _state(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


async def test_a_query_given_up_while_a_write_holds_the_store_never_runs(tmp_path):
    """A write holds the knowledge base (a long update, say) past a query's time limit: the
    query is answered 503 and gives up waiting then. It used to take the lock once the write
    was done and run in full, after its client had been answered, and such queries piled up
    behind long writes (the thread limiter's slot comes back when a thread is abandoned)."""
    limit = 1.0
    app = create_app(make_settings(tmp_path, sparql_timeout_s=limit), open_kb=open_unseeded)
    async for client in _client(app):
        kb = app.state.kb
        evaluated = []  # queries that got the lock and ran
        real_run = kb._store

        def store_for_a_query(*args, **kwargs):  # called once a read has the lock
            evaluated.append(threading.current_thread().name)
            return real_run(*args, **kwargs)

        held, release = threading.Event(), threading.Event()

        def write() -> None:
            with kb.transaction():
                held.set()
                release.wait(60)
        writer = threading.Thread(target=write)
        writer.start()
        try:
            assert held.wait(60)
            kb._store = store_for_a_query
            answers = [await client.get("/sparql", params={"query": q}, timeout=60)
                       for q in (HEAVY, "ASK {}")]
        finally:
            release.set()
            writer.join(60)
        # every abandoned query thread has given up by its own deadline, long past now
        await anyio.sleep(limit)
        kb._store = real_run
    assert [a.status_code for a in answers] == [503, 503], [a.text for a in answers]
    assert evaluated == [], f"{len(evaluated)} queries ran after their clients had a 503"
