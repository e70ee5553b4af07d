"""An independent checker of planner output, written from the problem definition only.

It reads the problem and schedule as plain JSON dicts and shares no code with ``planner``:
a schedule is valid when every task is done exactly once, by a robot that has its
capability and reaches its location, for its (possibly per-robot) duration, not before its
release, after all its predecessors, with each robot doing one task at a time and mobile
robots (speed > 0) travelling Euclidean distance / speed from their start location and
between consecutive tasks (every distance in the plane when the problem mixes 2-D and 3-D
locations: one metric, so the triangle inequality holds).
Deadlines may be missed only if the schedule reports exactly those tasks as ``late`` (and
``feasible`` false); the per-robot ``sequences`` must list each robot's tasks in the order
of the rows, and the exported STN must hold at its earliest times, which must be the rows'.
"""
from __future__ import annotations

import math

TOL = 1e-6


def violations(problem: dict, schedule: dict) -> list[str]:
    """Every broken constraint of ``schedule`` for ``problem`` (empty list: valid)."""
    out: list[str] = []
    robots = {r["id"]: r for r in problem["robots"]}
    tasks = {t["id"]: t for t in problem["tasks"]}
    locs = problem["locations"]
    mixed = len({len(c) for c in locs.values()}) > 1  # 2-D and 3-D: all in the plane
    rows = schedule["assignments"]
    by_task: dict[str, dict] = {}
    for row in rows:
        if row["task"] in by_task:
            out.append(f"task {row['task']} assigned twice")
        by_task[row["task"]] = row
    for tid in tasks:
        if tid not in by_task:
            out.append(f"task {tid} not assigned")
    for tid, row in by_task.items():
        task, robot = tasks.get(tid), robots.get(row["robot"])
        if task is None or robot is None:
            out.append(f"assignment {row} names an unknown task or robot")
            continue
        if task["capability"] not in robot["capabilities"]:
            out.append(f"{robot['id']} lacks {task['capability']} for task {tid}")
        if "reach" in robot and task["location"] not in robot["reach"]:
            out.append(f"{robot['id']} does not reach {task['location']} for task {tid}")
        dur = task.get("durations", {}).get(robot["id"], task["duration"])
        if abs(row["finish"] - row["start"] - dur) > TOL:
            out.append(f"task {tid} lasts {row['finish'] - row['start']} instead of {dur}")
        if row["start"] < task.get("release", 0) - TOL:
            out.append(f"task {tid} starts before its release")
        if row["start"] < -TOL:
            out.append(f"task {tid} starts before time 0")
        for p in task.get("predecessors", []):
            if p in by_task and by_task[p]["finish"] > row["start"] + TOL:
                out.append(f"task {tid} starts before its predecessor {p} finishes")
    for rid, robot in robots.items():
        mine = sorted((r for r in rows if r["robot"] == rid), key=lambda r: (r["start"], r["finish"]))
        speed = robot.get("speed", 0)
        here, free = robot["location"], 0.0
        if "sequences" in schedule and list(schedule["sequences"].get(rid, [])) != [
                r["task"] for r in mine]:
            out.append(f"sequences[{rid}] = {schedule['sequences'].get(rid)} but the rows give "
                       f"{[r['task'] for r in mine]}")
        for row in mine:
            there = tasks[row["task"]]["location"]
            move = _dist(locs[here], locs[there], mixed) / speed if speed > 0 else 0.0
            if row["start"] < free + move - TOL:
                out.append(f"{rid} cannot start task {row['task']} at {row['start']}: busy or "
                           f"travelling until {free + move}")
            here, free = there, row["finish"]
    if rows:
        last = max(r["finish"] for r in rows)
        if abs(schedule["makespan"] - last) > TOL:
            out.append(f"makespan {schedule['makespan']} is not the last finish {last}")
        if schedule["lower_bound"] > schedule["makespan"] + TOL:
            out.append("lower bound above the makespan")
        if "gap" in schedule and schedule["makespan"] > 0 and abs(
                schedule["gap"] - (schedule["makespan"] - schedule["lower_bound"])
                / schedule["makespan"]) > TOL:
            out.append(f"gap {schedule['gap']} does not match makespan and lower bound")
    late = sorted(tid for tid, row in by_task.items()
                  if tasks.get(tid, {}).get("deadline") is not None
                  and row["finish"] > tasks[tid]["deadline"] + TOL)
    if sorted(schedule.get("late", [])) != late:
        out.append(f"late tasks reported {schedule.get('late')} but really {late}")
    if "feasible" in schedule and schedule["feasible"] != (not late):
        out.append(f"feasible is {schedule['feasible']} but {len(late)} tasks are late")
    out.extend(_stn_violations(schedule))
    return out


def _dist(a: list, b: list, mixed: bool) -> float:
    if mixed:
        a, b = a[:2], b[:2]
    return math.dist(a, b)


def _stn_violations(schedule: dict) -> list[str]:
    """The exported STN's earliest times must satisfy every edge, and match the rows."""
    stn = schedule.get("stn")
    if not stn:
        return ["no stn"]
    out = []
    if stn.get("consistent") is not (not schedule.get("late")):
        out.append(f"stn consistent is {stn.get('consistent')} with late {schedule.get('late')}")
    t = stn["earliest"]
    for e in stn["edges"]:
        diff = t[e["to"]] - t[e["from"]]
        if e["lo"] is not None and diff < e["lo"] - TOL:
            out.append(f"stn edge {e} violated")
        # A late schedule breaks its deadline edges (origin -> finish) by definition.
        deadline_edge = e["from"] == stn["origin"] and e["to"].startswith("finish:")
        if e["hi"] is not None and diff > e["hi"] + TOL and not (deadline_edge and schedule.get("late")):
            out.append(f"stn edge {e} violated")
    for row in schedule["assignments"]:
        if abs(t[f"start:{row['task']}"] - row["start"]) > TOL:
            out.append(f"stn start of {row['task']} differs from the schedule")
    return out
