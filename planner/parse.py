"""Validation of a problem's JSON form (``problem.schema.json``) into a ``Problem``.

The checks run in stages: the top level's shape, the counts, each robot and task, cross
references, the work limits, precedence cycles, who can do each task, the time horizon.
Each stage collects all its errors and raises them as one ``ProblemError`` before the
next, whose checks rely on the earlier ones.
"""
from __future__ import annotations

import math
from typing import Any

from planner.errors import ProblemError
from planner.horizon import check_horizon
from planner.limits import check_counts, check_work
from planner.model import (DEADLINE_TOLERANCE, PROBLEM_METADATA, ROBOT_METADATA, TASK_METADATA,
                           Problem, Robot, Task, can_do)
from planner.precedence import find_cycle, topological

_TASK_FIELDS = {"id", "capability", "duration", "location", "predecessors", "durations",
                "release", "deadline", *TASK_METADATA}
_ROBOT_FIELDS = {"id", "capabilities", "location", "speed", "reach", *ROBOT_METADATA}
_PROBLEM_FIELDS = {"locations", "robots", "tasks", *PROBLEM_METADATA}


def _is_number(x: Any) -> bool:
    if not isinstance(x, (int, float)) or isinstance(x, bool):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:  # an int too large for a float (JSON allows any digits)
        return False


def _show(x: Any) -> str:
    """``repr`` for an error message, kept short (a huge JSON int has hundreds of digits)."""
    try:
        text = repr(x)
    except ValueError:  # int beyond Python's digit limit for str()
        return "a number too large"
    return text if len(text) <= 40 else text[:37] + "..."


def _is_name(x: Any) -> bool:
    return isinstance(x, str) and x != ""


def parse_problem(data: Any) -> Problem:
    """The ``Problem`` that ``data`` describes; raise ``ProblemError`` listing what is wrong."""
    errors = _Errors()
    err = errors.add

    if not isinstance(data, dict):
        raise ProblemError([{"loc": [], "msg": "a problem must be a JSON object"}])
    for key in data:
        if key not in _PROBLEM_FIELDS:
            err([key], f"unknown field {key!r}")
    locations_in = data.get("locations")
    robots_in = data.get("robots")
    tasks_in = data.get("tasks")
    locations: dict[str, tuple[float, ...]] = {}
    if not isinstance(locations_in, dict):
        err(["locations"], "required: an object of location name -> [x, y, z]")
    else:
        for name, xyz in locations_in.items():
            if not (isinstance(xyz, (list, tuple)) and len(xyz) in (2, 3)
                    and all(_is_number(c) for c in xyz)):
                err(["locations", name], "must be [x, y] or [x, y, z] numbers")
            else:
                locations[name] = tuple(float(c) for c in xyz)
    for key, value in (("robots", robots_in), ("tasks", tasks_in)):
        if not isinstance(value, list):
            err([key], "required: a list")
        elif not value:
            err([key], f"empty problem: no {key}")
    if errors:
        raise ProblemError(list(errors))

    check_counts(len(robots_in), len(tasks_in), err)  # before any per-item work
    if errors:
        raise ProblemError(list(errors))
    robots = [_parse_robot(i, r, err) for i, r in enumerate(robots_in)]
    tasks = [_parse_task(i, t, err) for i, t in enumerate(tasks_in)]
    if errors:
        raise ProblemError(list(errors))
    assert all(r is not None for r in robots) and all(t is not None for t in tasks)

    # Cross references.
    robot_ids = _unique_ids("robots", [r.id for r in robots], err)
    task_ids = _unique_ids("tasks", [t.id for t in tasks], err)
    for i, r in enumerate(robots):
        if r.location not in locations:
            err(["robots", i, "location"], f"unknown location {r.location!r}")
        for j, loc in enumerate(r.reach or ()):
            if loc not in locations:
                err(["robots", i, "reach", j], f"unknown location {loc!r}")
    for i, t in enumerate(tasks):
        if t.location not in locations:
            err(["tasks", i, "location"], f"unknown location {t.location!r}")
        for j, p in enumerate(t.predecessors):
            if p not in task_ids:
                err(["tasks", i, "predecessors", j], f"unknown predecessor {p!r} of task {t.id!r}")
            elif p == t.id:
                err(["tasks", i, "predecessors", j], f"task {t.id!r} cannot precede itself")
        for rid in t.durations:
            if rid not in robot_ids:
                err(["tasks", i, "durations", rid], f"unknown robot {rid!r}")
    if errors:
        raise ProblemError(list(errors))

    check_work(robots, tasks, err)
    if errors:
        raise ProblemError(list(errors))

    index = {t.id: i for i, t in enumerate(tasks)}
    preds = [[index[p] for p in t.predecessors] for t in tasks]
    if topological(len(tasks), preds) is None:
        cycle = find_cycle(preds)
        names = " -> ".join(tasks[c].id for c in cycle)
        err(["tasks", cycle[0], "predecessors"], f"precedence cycle: {names}")
        raise ProblemError(list(errors))

    # Every task needs a robot that can do it; say what is missing.
    for i, t in enumerate(tasks):
        with_cap = [r for r in robots if t.capability in r.capabilities]
        if not with_cap:
            err(["tasks", i, "capability"],
                f"no robot can do task {t.id!r}: no robot has capability {t.capability!r}")
            continue
        able = [r for r in with_cap if can_do(r, t)]
        if not able:
            err(["tasks", i, "location"],
                f"no robot can do task {t.id!r}: no robot with capability {t.capability!r} "
                f"reaches location {t.location!r} "
                f"(robots with it: {', '.join(r.id for r in with_cap)})")
            continue
        if t.deadline is not None:
            fastest = min(t.durations.get(r.id, t.duration) for r in able)
            if t.release + fastest > t.deadline + DEADLINE_TOLERANCE:
                err(["tasks", i, "deadline"],
                    f"task {t.id!r} cannot meet its deadline {t.deadline}: release {t.release} "
                    f"+ fastest duration {fastest} is later")
    if errors:
        raise ProblemError(list(errors))
    check_horizon(locations, robots, tasks, err)
    if errors:
        raise ProblemError(list(errors))
    meta = {k: data[k] for k in PROBLEM_METADATA if k in data}
    return Problem(locations=locations, robots=tuple(robots), tasks=tuple(tasks), metadata=meta)


def _unique_ids(kind: str, ids: list[str], err) -> set[str]:
    seen: set[str] = set()
    for i, x in enumerate(ids):
        if x in seen:
            err([kind, i, "id"], f"duplicate id {x!r}")
        seen.add(x)
    return seen


def _parse_robot(i: int, r: Any, err) -> Robot | None:
    loc = ["robots", i]
    if not isinstance(r, dict):
        err(loc, "a robot must be an object")
        return None
    n_before = len(err.__self__)
    for key in r:
        if key not in _ROBOT_FIELDS:
            err(loc + [key], f"unknown field {key!r}")
    if not _is_name(r.get("id")):
        err(loc + ["id"], "required: a non-empty string")
    caps = r.get("capabilities")
    if not (isinstance(caps, list) and all(_is_name(c) for c in caps)):
        err(loc + ["capabilities"], "required: a list of capability names")
    if not _is_name(r.get("location")):
        err(loc + ["location"], "required: a location name")
    speed = r.get("speed", 0.0)
    if not _is_number(speed) or speed < 0:
        err(loc + ["speed"], f"must be a number >= 0, got {_show(speed)}")
    reach = r.get("reach")
    if reach is not None and not (isinstance(reach, list) and all(_is_name(x) for x in reach)):
        err(loc + ["reach"], "must be a list of location names")
    if len(err.__self__) > n_before:
        return None
    meta = {k: r[k] for k in ROBOT_METADATA if k in r}
    return Robot(id=r["id"], capabilities=tuple(caps), location=r["location"],
                 speed=float(speed), reach=None if reach is None else tuple(reach), metadata=meta)


def _parse_task(i: int, t: Any, err) -> Task | None:
    loc = ["tasks", i]
    if not isinstance(t, dict):
        err(loc, "a task must be an object")
        return None
    n_before = len(err.__self__)
    for key in t:
        if key not in _TASK_FIELDS:
            err(loc + [key], f"unknown field {key!r}")
    if not _is_name(t.get("id")):
        err(loc + ["id"], "required: a non-empty string")
    if not _is_name(t.get("capability")):
        err(loc + ["capability"], "required: a capability name")
    if not _is_name(t.get("location")):
        err(loc + ["location"], "required: a location name")
    dur = t.get("duration")
    if not _is_number(dur):
        err(loc + ["duration"], f"required: a number of seconds, got {_show(dur)}")
    elif dur < 0:
        err(loc + ["duration"], f"negative duration {dur}")
    preds = t.get("predecessors", [])
    if not (isinstance(preds, list) and all(_is_name(p) for p in preds)):
        err(loc + ["predecessors"], "must be a list of task ids")
    elif len(set(preds)) != len(preds):
        err(loc + ["predecessors"], "lists a predecessor twice")
    overrides = t.get("durations", {})
    if not isinstance(overrides, dict):
        err(loc + ["durations"], "must be an object of robot id -> seconds")
    else:
        for rid, d in overrides.items():
            if not _is_number(d):
                err(loc + ["durations", rid], f"must be a number of seconds, got {_show(d)}")
            elif d < 0:
                err(loc + ["durations", rid], f"negative duration {d}")
    release = t.get("release", 0.0)
    if not _is_number(release) or release < 0:
        err(loc + ["release"], f"must be a number >= 0, got {_show(release)}")
    deadline = t.get("deadline")
    if deadline is not None and not _is_number(deadline):
        err(loc + ["deadline"], f"must be a number, got {_show(deadline)}")
    if len(err.__self__) > n_before:
        return None
    meta = {k: t[k] for k in TASK_METADATA if k in t}
    return Task(id=t["id"], capability=t["capability"], duration=float(dur),
                location=t["location"], predecessors=tuple(preds),
                durations={k: float(v) for k, v in overrides.items()},
                release=float(release), deadline=None if deadline is None else float(deadline),
                metadata=meta)


class _Errors(list):
    """The error list being collected; ``add`` is passed around as ``err``."""

    def add(self, loc: list, msg: str) -> None:
        self.append({"loc": loc, "msg": msg})

