"""``cassia demo`` (what ``make demo`` runs): the paper's kitchen unpacking service (§5,
Table 3) end to end through the HTTP API.

It starts ``cassia serve`` as a child process on a free loopback port over a data directory
(default ``./data``; the knowledge base is seeded on first start), lists the services offered
now, requests the unpacking service and follows its execution with a progress bar, prints the
schedule in Table 4's layout (tasks by start time; start, finish, agent) and where the objects
ended, writes a Gantt chart PNG, and prints where to look. ``--keep-serving`` leaves the
service running until Ctrl-C.

The service executes at ``--speed`` simulated seconds per wall second (its
``CASSIA_EXECUTION_TIME_SCALE``; default 20, so the kitchen's ~150 s take a few seconds).
"""
from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from clients.cli.paths import directory_problem
from clients.client import CassiaClient, CassiaError
from clients.console import (BAD_INPUT, FAILED, OK, follow_execution, port_number,
                             positive_float, report, schedule_table, table, why_ended)

SERVICE = "unpack_groceries_service"
STARTUP_S = 300  # the first start seeds the kitchen and runs the OWL reasoner


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "demo", help="run the kitchen demo through the HTTP API",
        description="Start the service on a loopback port, request the kitchen unpacking "
                    "service, print its schedule (paper Table 4 layout) and a Gantt chart.")
    parser.add_argument("--data", type=Path, default=Path("data"), metavar="DIR",
                        help="knowledge-base directory (default ./data; seeded on first start)")
    parser.add_argument("--out", type=Path, default=Path("artifacts"), metavar="DIR",
                        help="where the Gantt chart goes (default ./artifacts)")
    parser.add_argument("--port", type=port_number, default=0, help="port (default: a free one)")
    parser.add_argument("--speed", type=positive_float, default=20.0,
                        help="simulated seconds per wall second while executing (default 20)")
    parser.add_argument("--keep-serving", action="store_true",
                        help="leave the service running until Ctrl-C")
    parser.set_defaults(func=run)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_service(data: Path, port: int, log_path: Path,
                  speed: float = 1.0) -> tuple[subprocess.Popen, str]:
    """``cassia serve`` as a child process; returns it and its URL once ``/health`` answers.
    Raises :class:`CassiaError` if it exits or is not healthy within :data:`STARTUP_S`."""
    url = f"http://127.0.0.1:{port}"
    env = {k: v for k, v in os.environ.items() if k not in ("CASSIA_HOST", "CASSIA_PORT")}
    env["CASSIA_EXECUTION_TIME_SCALE"] = str(speed)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "ab") as log:
        proc = subprocess.Popen([sys.executable, "-m", "clients.cli", "serve", "--port",
                                 str(port), "--data", str(data)],
                                stdout=log, stderr=subprocess.STDOUT, env=env)
    deadline = time.monotonic() + STARTUP_S
    with CassiaClient(url, timeout=2.0) as probe:
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                raise CassiaError(f"the service exited ({proc.returncode}); see {log_path}")
            try:
                probe.health()
                return proc, url
            except CassiaError:
                time.sleep(0.3)
    stop_service(proc)
    raise CassiaError(f"the service was not healthy within {STARTUP_S} s; see {log_path}")


def stop_service(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def planned_places(tasks: list[dict[str, Any]], assignments: list[dict[str, Any]]) -> dict:
    """Where each object is once the schedule is done: the surface of the last-finishing task
    on it (paper Table 3: every task moves one object to its surface)."""
    finish = {str(a["task"]): a["finish"] for a in assignments}
    places: dict[str, tuple[float, str]] = {}
    for t in tasks:
        if t.get("object") and t.get("surface") and str(t["id"]) in finish:
            end = finish[str(t["id"])]
            if t["object"] not in places or end >= places[t["object"]][0]:
                places[t["object"]] = (end, t["surface"])
    return {obj: surface for obj, (_, surface) in sorted(places.items())}


def run(args: argparse.Namespace) -> int:
    for option, path in (("--data", args.data), ("--out", args.out)):
        if why := directory_problem(path):  # before the service starts (and seeds --data)
            print(f"cassia demo: {option} {path}: {why}", file=sys.stderr)
            return BAD_INPUT
    log_path = args.out / "demo-service.log"
    from ontology import STORE_FILE
    first = "" if (args.data / STORE_FILE).exists() else "its first start seeds the kitchen; "
    print(f"cassia demo: starting the service over {args.data.resolve()} "
          f"({first}log in {log_path})", flush=True)
    try:
        proc, url = start_service(args.data, args.port or free_port(), log_path,
                                  args.speed)
    except CassiaError as error:
        return report("cassia demo", error)
    try:
        with CassiaClient(url, data_dir=args.data, timeout=120.0) as client:
            code = _demo(client, args)
        print(f"\nAPI docs: {url}/docs\nweb page: {url}/\nSPARQL:   {url}/sparql")
        if args.keep_serving and code == OK:
            print("serving; Ctrl-C to stop", flush=True)
            while proc.poll() is None:
                time.sleep(0.5)
        else:
            print("(the service stops with the demo; `cassia demo --keep-serving` keeps it up, "
                  "`cassia serve` runs it alone)")
        return code
    except CassiaError as error:
        return report("cassia demo", error)
    finally:
        stop_service(proc)


def new_delivery(client: CassiaClient, recipe: str = "unpack_groceries") -> list[str]:
    """Put the groceries the recipe unpacks back into the box where an earlier run (the
    data directory is kept) left them elsewhere: a request for work already done is
    refused. Returns the objects moved."""
    moved = sorted({t.object for t in client.recipes.get(recipe).tasks if t.object})
    where = client.state().objects
    back = [o for o in moved if o in where and where[o].surface != "box"]
    for obj in back:
        client.record_event({"entity": obj, "kind": "location", "value": "box",
                             "relation": "inside"})
    return back


def _demo(client: CassiaClient, args: argparse.Namespace) -> int:
    from clients.cli.services import offered

    back = new_delivery(client)
    if back:
        print(f"\nA new delivery: {', '.join(back)} back in the grocery box (an earlier "
              f"demo put them away).")
    rows = offered(client)
    print("\nServices offered now:")
    print(table(("service", "recipe", "offered", "missing"),
                [(o["service"], o["recipe"], "yes" if o["possible"] else "no",
                  ", ".join(o["missing"])) for o in rows]))
    if not any(o["service"] == SERVICE and o["possible"] for o in rows):
        print(f"cassia demo: {SERVICE} is not offered now", file=sys.stderr)
        return FAILED

    print(f"\nRequesting {SERVICE}...", flush=True)
    request = client.request_service(SERVICE)
    assignments = request.schedule.get("assignments", [])
    print(f"  recipe {request.recipe}, planned by {request.schedule.get('method')}; "
          f"executing at {args.speed:g}x")
    for actor, why in sorted(request.excluded.items()):
        print(f"  left out: {actor} ({why})")
    for task, why in request.skipped.items():
        print(f"  skipped: task {task} ({why})")
    status, events = follow_execution(client, request.execution, len(assignments))
    print(f"\nExecution {request.execution}: {status}{why_ended(events)}\n\n"
          "Planned schedule (paper Table 4 layout):")
    print(schedule_table(assignments))
    measured = measured_segments(events)
    if measured:
        print("\nAs executed in the simulated kitchen (handed-over tasks list their agents "
              "as A+B):")
        print(schedule_table(measured))
    state = client.state()
    moved = planned_places(request.problem.get("tasks", []), assignments)
    print("\nWhere the objects are now (knowledge base), and where the plan puts them:")
    print(table(("object", "now", "planned"),
                [(o, f"{p.relation} {p.surface}", moved.get(o, ""))
                 for o, p in sorted(state.objects.items())]))
    _gantt(request.schedule, measured, args.out)
    return OK if status == "succeeded" else FAILED


def measured_segments(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The execution as it ran, from its events: each task's simulated start and finish, and
    for a task handed over (the paper's allocate-then-decompose) one segment per agent, split
    at the times the item was let go. Empty when the events carry no simulated times (the
    replay executor follows the plan)."""
    starts = {e["task"]: e["sim_time"] for e in events
              if e.get("type") == "task_started" and e.get("sim_time") is not None}
    handovers = {e["task"]: e for e in events if e.get("type") == "handover"}
    segments = []
    for e in events:
        if e.get("type") != "task_finished" or e["task"] not in starts:
            continue
        task, start, finish = e["task"], starts[e["task"]], e.get("sim_time")
        ho = handovers.get(task)
        agents = ho["agents"] if ho else [e.get("robot")]
        cuts = [start, *(ho.get("times", []) if ho else []), finish]
        if len(cuts) != len(agents) + 1:  # no times given: one bar for the whole team
            agents, cuts = ["+".join(agents)], [start, finish]
        segments += [{"task": task, "robot": who, "start": a, "finish": b}
                     for who, a, b in zip(agents, cuts, cuts[1:])]
    return segments


def _gantt(schedule: dict[str, Any], measured: list[dict[str, Any]], out: Path) -> None:
    from clients.gantt import draw_gantt

    out.mkdir(parents=True, exist_ok=True)
    path = draw_gantt(schedule, out / "kitchen-gantt.png",
                      title=f"{SERVICE} as planned: makespan {schedule.get('makespan', 0):.1f} s")
    print(f"\nGantt chart (planned): {path.resolve()}")
    if measured:
        makespan = max(seg["finish"] for seg in measured)
        shared = {seg["task"] for seg in measured
                  if sum(s["task"] == seg["task"] for s in measured) > 1}
        path = draw_gantt({"assignments": [], "makespan": makespan},
                          out / "kitchen-gantt-executed.png",
                          title=f"{SERVICE} as executed: makespan {makespan:.1f} s",
                          handovers=[s for s in measured if s["task"] in shared]
                          + [s for s in measured if s["task"] not in shared])
        print(f"Gantt chart (executed, handovers hatched): {path.resolve()}")
