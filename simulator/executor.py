"""Execute a planner schedule in the pybullet kitchen, in simulated time (paper section 5).

Every task runs for real: approach, grasp (a fixed constraint), carry along a trajectory,
place, retreat; CAPDI drives along its path; the fridge door opens by its motor before a
fridge task and closes after the last one. All active tasks advance each physics step, so
robots move at the same time. A task starts at
``max(scheduled start, predecessors' measured finish, its agents free)``; one whose
predecessor failed fails as it starts, without being done, and so does one whose agent
cannot hold its object (:func:`simulator.grip.cannot_hold`). Per task we
record the simulated start, finish and outcome (the object rests on the target surface,
from contact points, and stands upright: within UPRIGHT_TOLERANCE, a carton on its side is not
put away); the measured makespan is the last finish.

Handover (allocate-then-decompose, paper section 4.3): ``handover_policy(task, waypoints,
current_agent, free_agents, kitchen)`` (called when the task starts, the world as it is then)
returns consecutive segments ``(agent, first, last)`` over the
task's carry waypoints; agent A carries the object to waypoint ``last`` and puts it down on
the surface there, agent B picks it up and continues. Default: one segment.

``run(...)`` is a generator of progress events (dicts) ending with the result;
``execute(...)`` runs it to the end.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

from planner import Problem
from simulator import grip, motion, penetration, placement
from simulator.declared_reach import undeclared_segment
from simulator.manipulation import (destination, handover_point, pick_and_place,
                                    planned_waypoints, unreachable_segment)
from simulator.motion import MotionError
from simulator.results import ExecutionError, ExecutionResult, TaskRecord, xyz
from simulator.world import DT, Kitchen

HandoverPolicy = Callable[[dict, np.ndarray, str, list, Kitchen], list]


def single_agent_policy(task: dict, waypoints: np.ndarray, current_agent: str,
                        free_agents: list[str], kitchen: Kitchen) -> list[tuple[str, int, int]]:
    """The default: the assigned agent does the whole task."""
    return [(current_agent, 0, len(waypoints) - 1)]


# -- the executor ---------------------------------------------------------------------------
def _assignments(schedule: Any) -> list[dict]:
    data = schedule.to_dict() if hasattr(schedule, "to_dict") else schedule
    if not isinstance(data, dict) or not isinstance(data.get("assignments"), list):
        raise ExecutionError("schedule: expected a dict with an 'assignments' list")
    out = []
    for i, a in enumerate(data["assignments"]):
        for key in ("task", "robot", "start", "finish"):
            if key not in a:
                raise ExecutionError(f"schedule.assignments[{i}]: missing {key!r}")
        out.append(a)
    return out


def run(schedule: Any, problem: Problem, *, handover_policy: HandoverPolicy | None = None,
        seed: int = 0, kitchen: Kitchen | None = None, scenario: str | None = None,
        start: Mapping[str, str] | None = None) -> Iterator[dict]:
    """Execute ``schedule`` (a ``planner.Schedule`` or its dict); yield progress events.

    Events: ``{"event": "task_started"|"task_finished"|"object_moved"|"handover"|
    "object_disturbed"|"done", "time": t, ...}``; the last one (``done``) carries
    ``"result"``: an ExecutionResult. ``object_disturbed``: an item nobody holds moved more
    than DISTURBED (``from``, ``position``, the other ``tasks`` running then); also in
    ``ExecutionResult.disturbances``.
    ``seed`` is accepted for API symmetry: the simulation has no randomness.
    ``start``: where the items are when the execution begins (object -> surface, or a named
    location on one), e.g. put away by an earlier execution; items it leaves out, or puts in
    the box, start where the kitchen builds them (in the box). None: all in the box, the
    world exactly as built. An item a task moves that the kitchen cannot place there raises
    ExecutionError; any other is set aside (:func:`simulator.placement.place`).
    """
    policy = handover_policy or single_agent_policy
    tasks = {t.id: t for t in problem.tasks}
    robots = {r.id: r for r in problem.robots}
    plan = _assignments(schedule)
    for i, a in enumerate(plan):
        if a["task"] not in tasks:
            raise ExecutionError(f"schedule.assignments[{i}].task: unknown task {a['task']!r}")
        if a["robot"] not in robots:
            raise ExecutionError(f"schedule.assignments[{i}].robot: unknown robot {a['robot']!r}")
    missing = sorted(set(tasks) - {a["task"] for a in plan})
    if missing:
        raise ExecutionError(f"schedule: tasks not scheduled: {missing}")
    own = kitchen is None
    if kitchen is None:
        kitchen = Kitchen(scenario or problem.metadata.get("name") or "kitchen-sim1")
    try:  # a kitchen built here is closed however the run ends (also when refused)
        for r in robots:
            if r not in kitchen.mounts:
                raise ExecutionError(f"problem.robots: {r!r} is not in the kitchen scenario")
        for i, t in enumerate(problem.tasks):
            if _meta(t)["object"] not in kitchen.objects:
                raise ExecutionError(f"problem.tasks[{i}].object: {t.metadata['object']!r} is "
                                     f"not an item of the kitchen (known: "
                                     f"{', '.join(kitchen.objects)})")
        moved = {t.metadata.get("object") for t in problem.tasks}
        nowhere = sorted(moved & set(kitchen.extra_objects) - set(start or {}))
        if nowhere:  # it is built aside, out of every robot's reach
            raise ExecutionError(f"start: {nowhere[0]!r} has no recorded location")
        kitchen.reset()
        _place(kitchen, start, moved)
        # _loop takes the items' rest poses as it begins: after placing, which therefore
        # is no disturbance
        yield from _loop(kitchen, plan, tasks, robots, policy, problem.locations)
    finally:
        if own:
            kitchen.close()


def _place(kitchen: Kitchen, start: Mapping[str, str] | None, moved: set) -> None:
    """Put the items where ``start`` says (nothing to do, no physics step, for None or an
    all-in-the-box start: the scenario runs stay bit-identical); those no task ``moved``
    are optional."""
    if not start:
        return
    try:
        placement.place(kitchen, start, optional=set(start) - moved)
    except placement.PlacementError as exc:
        raise ExecutionError(f"start: {exc}") from exc


def _loop(kitchen: Kitchen, plan: list[dict], tasks: dict, robots: dict,
          policy: HandoverPolicy, locations: Mapping[str, Any]) -> Iterator[dict]:
    plan = sorted(plan, key=lambda a: (a["start"], a["task"]))
    records = {}
    for a in plan:
        t = tasks[a["task"]]
        records[t.id] = TaskRecord(t.id, t.metadata.get("object", ""), [a["robot"]],
                                   float(a["start"]), float(a["finish"]),
                                   target_surface=_target_surface(kitchen, t, locations))
    pending = [a for a in plan]
    active: dict[str, tuple[Iterator[None], list[str], list]] = {}
    owner: dict[str, str] = {}  # agent -> the running task that uses it
    fridge_users = 0
    now, steps = 0.0, 0
    log: list = []
    # Where each item not in a hand came to rest, to catch items knocked by a carry: where
    # it is as the run begins, so where the start placed it.
    rest = {o: np.asarray(kitchen.object_pose(o)[0], float) for o in kitchen.objects}
    knocked: dict[str, np.ndarray] = {}  # item -> where it was at the last check (moving)
    settling: set[str] = set()  # just put down
    disturbances: list[dict] = []
    watch = penetration.FurnitureWatch(kitchen)  # on each task's record as it goes
    declared = {r: robots[r].reach for r in robots}  # the problem's reach, for splits

    def free_agents(task_id: str, current: str) -> list[str]:
        rec = records[task_id]
        # nor one that cannot hold the task's object (payload, gripper opening), as the
        # problem says (the planner left it out of the task) or the kitchen's arm models do
        meta = tasks[task_id].metadata.get("meta")
        unfit = (meta.get("cannot_hold") or {}) if isinstance(meta, dict) else {}
        out = []
        for rid in robots:
            if (rid == current or "PickAndPlace" not in robots[rid].capabilities or rid in unfit
                    or grip.cannot_hold(kitchen, rid, rec.object)):
                continue
            overlap = any(b["robot"] == rid and b["start"] < rec.planned_finish
                          and b["finish"] > rec.planned_start for b in plan)
            if not overlap and rid not in owner:
                out.append(rid)
        return out

    def program(task_id: str, agent: str) -> Iterator[None]:
        nonlocal fridge_users
        t = _meta(tasks[task_id])
        rec = records[task_id]
        obj = rec.object
        if grip.cannot_hold(kitchen, agent, obj):  # fails the task, saying why
            raise MotionError(grip.cannot_hold(kitchen, agent, obj))
        dest = destination(t)
        # a place the kitchen does not have fails the task here, naming it (MotionError)
        place = motion.slot_xyz(kitchen, obj, dest, locations.get(dest))
        fridge = rec.target_surface == "fridge" or kitchen.surface_of(obj) == "fridge"
        if fridge:
            fridge_users += 1
            yield from motion.door(kitchen, True)
        wps = planned_waypoints(kitchen, obj, place)
        segments = policy(t, wps, agent, free_agents(task_id, agent), kitchen)
        _check_segments(segments, len(wps), task_id)
        problem_ = ("" if segments == [(agent, 0, len(wps) - 1)]
                    else undeclared_segment(segments, agent, t["location"], dest, declared)
                    or unreachable_segment(kitchen, obj, segments, wps, place))
        if problem_:
            # a split the agents cannot carry out: the assigned agent does the whole task
            rec.notes.append(f"handover rejected: {problem_}")
            segments = [(agent, 0, len(wps) - 1)]
        rec.agents = [s[0] for s in segments]
        speed = robots[agent].speed or 0.3
        try:
            yield from _segments(task_id, agent, obj, rec, speed, segments, wps, place)
        except MotionError:
            if fridge:
                fridge_users -= 1  # the door stays as it is; the next fridge task uses it
            raise
        if fridge:
            fridge_users -= 1
            if fridge_users == 0:
                yield from motion.door(kitchen, False)

    def _segments(task_id, agent, obj, rec, speed, segments, wps, place) -> Iterator[None]:
        # one pick-and-place per segment; between them the item rests on the surface there
        for k, (who, i0, i1) in enumerate(segments):
            last = k == len(segments) - 1
            target = place if last else handover_point(kitchen, obj, wps[i1])
            if not last:
                rec.handover_points.append(xyz(target))
            while owner.get(who, task_id) != task_id:  # a borrowed agent finishes its own task
                yield
            owner[who] = task_id
            kitchen.reserved[obj] = target  # other carries keep clear of it
            try:
                yield from pick_and_place(kitchen, who, obj, target,
                                          robots[who].speed or speed, log)
                if not last:
                    rec.handover_times.append(round(now, 4))  # the run loop's clock
            finally:
                kitchen.reserved.pop(obj, None)
                if who != agent:
                    owner.pop(who, None)

    while pending or active:
        # start every task whose time, predecessors and agent allow it
        for a in list(pending):
            t = tasks[a["task"]]
            if now + 1e-9 < a["start"] or a["robot"] in owner:
                continue
            if any(records[pid].finish is None for pid in t.predecessors):
                continue
            pending.remove(a)
            owner[a["robot"]] = t.id
            rec = records[t.id]
            rec.start = now
            # a task whose task before it failed is not done (the item is not where it needs)
            failed = sorted(pid for pid in t.predecessors if not records[pid].ok)
            active[t.id] = (_not_done(rec, failed[0]) if failed else program(t.id, a["robot"]),
                            [a["robot"]], [])
            yield {"event": "task_started", "time": round(now, 4), "task": t.id,
                   "agent": a["robot"], "object": rec.object}
        if not active:
            # nothing moves: jump to the next scheduled start (the world is at rest)
            nxt = min(a["start"] for a in pending)
            now = max(now, nxt)
            if all(any(records[p].finish is None for p in tasks[a["task"]].predecessors)
                   for a in pending):
                raise ExecutionError("schedule: remaining tasks wait on unfinished tasks")
            continue
        done = []
        for tid, (gen, agents, _) in active.items():
            try:
                next(gen)
            except StopIteration:
                done.append(tid)
            except MotionError as exc:
                records[tid].error = str(exc)
                gen.close()  # runs the program's cleanup (releases borrowed agents)
                done.append(tid)
        kitchen.step()
        steps += 1
        now += DT
        watch.check(now, records, active, owner)
        for ev in log:
            kind, agent, obj = ev
            if kind == "no_clear_path":
                for tid in active:
                    if records[tid].object == obj:
                        records[tid].notes.append(
                            f"{agent} found no carry clear of the other items; its planned "
                            f"carry may touch them")
                continue
            if kind == "release":  # it rests where it is at the next check (it may drop)
                settling.add(obj)
            else:
                rest.pop(obj, None)
                knocked.pop(obj, None)
            yield {"event": "object_moved" if kind == "release" else "object_grasped",
                   "time": round(now, 4), "agent": agent, "object": obj,
                   "position": xyz(kitchen.object_pose(obj)[0])}
        log.clear()
        if steps % CHECK_EVERY == 0:
            for obj in settling:
                rest[obj] = np.asarray(kitchen.object_pose(obj)[0], float)
            settling.clear()
            for obj, pos in _disturbed(kitchen, rest, knocked):
                # which running task did it is not known (contacts are not tracked): all
                # of them, but for the item's own (arm links pass through items)
                ev = {"time": round(now, 4), "object": obj, "from": xyz(rest[obj]),
                      "position": xyz(pos),
                      "tasks": sorted(t for t in active if records[t].object != obj)}
                disturbances.append(ev)
                yield {"event": "object_disturbed", **ev}
        for tid in done:
            del active[tid]
            rec = records[tid]
            for who in [w for w, tk in owner.items() if tk == tid]:
                del owner[who]
            rec.finish = now
            rec.final_surface = kitchen.surface_of(rec.object)
            rec.final_tilt = kitchen.tilt_of(rec.object)
            standing = rec.final_tilt <= UPRIGHT_TOLERANCE
            if rec.final_surface == rec.target_surface and not standing:
                rec.notes.append(f"{rec.object} is on {rec.final_surface} but not standing: "
                                 f"{rec.final_tilt:.0f} degrees from upright")
            rec.ok = not rec.error and rec.final_surface == rec.target_surface and standing
            if len(rec.agents) > 1:
                yield {"event": "handover", "time": round(now, 4), "task": tid,
                       "agents": rec.agents, "points": rec.handover_points,
                       "times": rec.handover_times}
            yield {"event": "task_finished", "time": round(now, 4), "task": tid,
                   "agent": "+".join(rec.agents), "agents": list(rec.agents), "ok": rec.ok,
                   "surface": rec.final_surface, "error": rec.error,
                   "penetration": rec.penetration}
    makespan = max((r.finish or 0.0) for r in records.values())
    objects = {o: kitchen.surface_of(o) for o in kitchen.objects}
    result = ExecutionResult(kitchen.scenario, records, makespan, steps, objects, disturbances)
    yield {"event": "done", "time": round(now, 4), "makespan": round(makespan, 4),
           "result": result}


UPRIGHT_TOLERANCE = 20.0  # degrees: more and the item lies or leans on something
DISTURBED = 0.05   # m a resting item may shift without being carried (neighbours' nudges)
CHECK_EVERY = 30   # physics steps (0.5 s) between checks for knocked items


def _disturbed(kitchen: Kitchen, rest: dict, knocked: dict) -> list[tuple[str, np.ndarray]]:
    """Items not in a hand that moved more than DISTURBED from where they came to rest,
    each reported once; a knocked item is at rest again when it moved < 5 mm since the
    last check (``rest`` then follows it). Cost O(items) per check."""
    out = []
    for obj in list(rest):
        pos = np.asarray(kitchen.object_pose(obj)[0], float)
        if obj in knocked:
            if np.linalg.norm(pos - knocked[obj]) < 0.005:
                del knocked[obj]
                rest[obj] = pos
            else:
                knocked[obj] = pos
        elif np.linalg.norm(pos - rest[obj]) > DISTURBED:
            out.append((obj, pos))
            knocked[obj] = pos
    return out


def _not_done(rec: TaskRecord, before: str) -> Iterator[None]:
    """The program of a task that must not run: it ends at once, failed, saying why."""
    rec.error = f"task {before} before it was not done"
    yield from ()


def _target_surface(kitchen: Kitchen, task: Any, locations: Mapping[str, Any]) -> str:
    """The surface the task puts its object on ("" when the kitchen has none there: the
    task fails as it starts, saying why)."""
    dest = destination(_meta(task))
    try:
        return motion.surface_at(kitchen, dest, locations.get(dest))
    except MotionError:
        return ""


def _meta(task) -> dict:
    d = {"id": task.id, "capability": task.capability, "location": task.location,
         "duration": task.duration, "predecessors": list(task.predecessors)}
    d.update(task.metadata)
    if "action" not in d or "object" not in d:
        raise ExecutionError(f"task {task.id}: needs 'action' and 'object' metadata")
    return d


def _check_segments(segments, n: int, task_id: str) -> None:
    if not segments:
        raise ExecutionError(f"handover_policy for task {task_id}: returned no segments")
    expect = 0
    for k, seg in enumerate(segments):
        if len(seg) != 3:
            raise ExecutionError(f"handover_policy for task {task_id}: segment {k} is not "
                                 "(agent, first, last)")
        _, i0, i1 = seg
        if i0 != expect or not (i0 <= i1 < n):
            raise ExecutionError(f"handover_policy for task {task_id}: segment {k} "
                                 f"({i0}, {i1}) is not consecutive within 0..{n - 1}")
        expect = i1
    if expect != n - 1:
        raise ExecutionError(f"handover_policy for task {task_id}: segments end at {expect}, "
                             f"not at the last waypoint {n - 1}")


def execute(schedule: Any, problem: Problem, *, handover_policy: HandoverPolicy | None = None,
            seed: int = 0, kitchen: Kitchen | None = None,
            on_event: Callable[[dict], None] | None = None,
            start: Mapping[str, str] | None = None) -> ExecutionResult:
    """Run :func:`run` to the end; call ``on_event`` for every event; return the result."""
    result = None
    for ev in run(schedule, problem, handover_policy=handover_policy, seed=seed,
                  kitchen=kitchen, start=start):
        if on_event is not None:
            on_event(ev)
        if ev["event"] == "done":
            result = ev["result"]
    assert result is not None
    return result
