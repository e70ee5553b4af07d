"""Execution in the simulated pybullet kitchen (``simulator.executor.run``), as an executor of
:class:`server.executions.ExecutionRunner`.

The simulator is a blocking generator of progress events; it runs in a thread of its own
and hands events over a queue. Events are relayed no faster than ``execution_time_scale``
simulated seconds per wall second (slower if the physics takes longer). A task's outcome is
the simulator's (``ok``: the object rests on the target surface); its object's location is
the surface the simulator found it on, under the recipe's name for the place the task put
it at when that place is on it (``fridge_shelf``, a spot a user added on the table).
Cancelling stops the simulation at its next event.

Running tasks are handed over by spatial suitability (the paper's allocate-then-decompose:
:mod:`simulator.suitability.kitchen_policy`), so an execution's events include ``handover``;
never to a robot that another running execution still needs.
:func:`auto` (the default executor) simulates what the kitchen can simulate — its robots, and
tasks that say which object they move to a place over one of its surfaces — and replays
anything else. An object a user added to the knowledge base is built into the kitchen as a
box of its recorded mass and dimensions (:func:`added_objects`); one without them is
replayed (:func:`auto`) or refused (:func:`pybullet`), saying why.

The kitchen starts as the knowledge base says it is (:func:`start_state`): its objects stand
where their last recorded locations are (:mod:`simulator.placement`), not in the grocery box
the kitchen is built with, so a second execution does not "unpack" groceries an earlier one
put away, and carries pass the items really on the shelves; a place the kitchen does not
have stands for the first one it is part of that it has (a user's spot on the table: the
table). :func:`auto` replays when the kitchen cannot place an object the problem moves there
(a surface it does not have); one it does not move is set aside instead.
"""
from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Collection, Mapping
from datetime import datetime, timezone
from typing import Any

import anyio
import anyio.to_thread

import planner
from server.execution_record import ExecutionRefused, problem_task, task_object
from server.replay_executor import replay
from simulator.results import ExecutionError

log = logging.getLogger("server.sim_executor")
_END = object()
POLL_S = 0.02


async def pybullet(runner: Any, ex: Any) -> None:
    """Simulate the execution, from where the knowledge base says the objects are; an
    object the kitchen does not have is built from the knowledge base's facts, and one that
    cannot be (:func:`added_objects`) refuses the execution, saying why."""
    added, unbuilt = await anyio.to_thread.run_sync(added_objects, runner.kb, ex.problem)
    if unbuilt:
        raise ExecutionRefused(_why_unbuilt(unbuilt))
    start = await anyio.to_thread.run_sync(start_state, runner.kb, added)
    await _simulate(runner, ex, start, added)


def added_objects(kb: Any, problem: dict) -> tuple[dict[str, Any], dict[str, str]]:
    """``(built, unbuilt)``: the objects the problem's tasks move that the kitchen is not
    built with -> the box the kitchen builds for each from the knowledge base's mass, width
    (the grasp span), depth and height (:func:`simulator.objects.spec_from_record`), and
    those it cannot build -> why (a fact missing or out of range, no such object, no
    knowledge base). Blocking (SPARQL) when there are any: call it in a worker thread."""
    from simulator.objects import OBJECTS, spec_from_record

    names = sorted({t["object"] for t in problem.get("tasks", [])
                    if isinstance(t.get("object"), str)} - set(OBJECTS))
    if not names:
        return {}, {}
    if kb is None:
        return {}, {n: f"no knowledge base says what {n!r} is" for n in names}
    from ontology import crud

    records = {o["id"]: o for o in crud.list_(kb, "object")}
    built, unbuilt = {}, {}
    for name in names:
        try:
            if name not in records:
                raise ValueError(f"{name!r} is no object of the knowledge base")
            built[name] = spec_from_record(records[name])
        except ValueError as exc:
            unbuilt[name] = str(exc)
    return built, unbuilt


def _why_unbuilt(unbuilt: Mapping[str, str]) -> str:
    name = min(unbuilt)
    return f"{name!r} is not an item of the kitchen, and it cannot build it: {unbuilt[name]}"


def start_state(kb: Any, added: Collection[str] = ()) -> dict[str, str]:
    """Where the kitchen's objects are now, by the knowledge base: object -> surface (``on``
    or ``inside`` it alike: the kitchen stands an item on the surface of what holds it).
    A place the kitchen does not have counts as the first place it is part of that the
    kitchen has (a spot a user added on the table is the table). Objects without a recorded
    location, objects the kitchen does not have (but the ``added`` ones it is built with:
    :func:`added_objects`), or no knowledge base, are left out (they start where the kitchen
    builds them, or nowhere). Blocking (SPARQL): call it in a worker thread."""
    if kb is None:
        return {}
    from ontology import crud
    from ontology import state as kb_state
    from simulator.objects import OBJECTS
    from simulator.placement import LOCATION_SURFACE

    where = kb_state.state(kb)["objects"]
    known = {*LOCATION_SURFACE, *LOCATION_SURFACE.values()}
    mine = {obj: where[obj]["surface"] for obj in sorted(set(where) & {*OBJECTS, *added})}
    if set(mine.values()) <= known:
        return mine
    part_of = {p["id"]: p.get("part_of") for p in crud.list_(kb, "surface")}
    return {obj: _kitchen_place(place, part_of, known) for obj, place in mine.items()}


def surface_names(kb: Any, problem: dict) -> dict[str, str]:
    """The surfaces the problem's tasks name (``surface``) -> the kitchen's surface each is
    (itself, the surface of one of its named places, or up its ``part_of`` chain): a task
    that ends on that surface leaves its object where the recipe says, under the recipe's
    name for it (the fridge's shelf, a spot a user added on the table). Blocking (SPARQL):
    call it in a worker thread."""
    from ontology import crud
    from simulator.placement import LOCATION_SURFACE

    named = {t["surface"] for t in problem.get("tasks", []) if t.get("surface")}
    known = {*LOCATION_SURFACE, *LOCATION_SURFACE.values()}
    part_of = ({p["id"]: p.get("part_of") for p in crud.list_(kb, "surface")}
               if kb is not None and not named <= known else {})
    out = {}
    for name in named:
        place = _kitchen_place(name, part_of, known)
        if place in known:
            out[name] = LOCATION_SURFACE.get(place, place)
    return out


def _kitchen_place(place: str, part_of: Mapping[str, str | None], known: set[str]) -> str:
    """``place``, or the first place up its ``part_of`` chain the kitchen has (``place`` when
    none is: the kitchen then cannot put the object there, and says so)."""
    seen, at = set(), place
    while at is not None and at not in seen:
        if at in known:
            return at
        seen.add(at)
        at = part_of.get(at)
    return place


async def _simulate(runner: Any, ex: Any, start: Mapping[str, str],
                    added: Mapping[str, Any]) -> None:
    """Run the simulation from ``start``, in a kitchen built with the ``added`` objects too
    (:func:`added_objects`), and relay its events (see the module's docstring); both are read
    once, before, so :func:`auto`'s check and the run see the same state."""
    from simulator.executor import run  # pybullet is imported only when this executor runs

    problem = planner.Problem.from_dict(ex.problem)
    events: queue.Queue = queue.Queue()
    stop = threading.Event()

    def simulate() -> None:
        try:
            from simulator.suitability.kitchen_policy import kitchen_handover_policy
            from simulator.world import Kitchen

            kitchen = Kitchen(runner.scenario, extra_objects=added)
            steps = run(ex.schedule, problem, kitchen=kitchen, start=start,
                        handover_policy=not_borrowing_elsewhere(
                            kitchen_handover_policy(runner.scenario), runner, ex.id))
            try:
                for event in steps:
                    if stop.is_set():
                        break
                    if event["event"] == "object_moved":  # where, told now: the run is ahead
                        event = {**event, "surface": put_down_on(kitchen, event["position"])}
                    events.put(event)
            finally:
                steps.close()
                kitchen.close()
        except BaseException as exc:  # handed to the event loop, raised there
            events.put(exc)
        finally:
            events.put(_END)

    names = await anyio.to_thread.run_sync(surface_names, runner.kb, ex.problem)
    doors = await anyio.to_thread.run_sync(runner.doors.session, ex.problem)
    refused: dict[str, str] = {}  # task -> why its device would not act
    threading.Thread(target=simulate, name=f"sim-{ex.id}", daemon=True).start()
    origin = anyio.current_time()
    try:
        while True:
            try:
                event = events.get_nowait()
            except queue.Empty:
                await anyio.sleep(POLL_S)
                continue
            if event is _END:
                return
            if isinstance(event, BaseException):
                if isinstance(event, ExecutionError):  # the problem does not fit the kitchen
                    raise ExecutionRefused(str(event)) from event
                raise event
            await anyio.sleep_until(origin + float(event.get("time", 0.0)) / runner.time_scale)
            await _relay(runner, ex, event, doors, refused, names)
    finally:
        stop.set()
        with anyio.CancelScope(shield=True):
            await doors.close()


def put_down_on(kitchen: Any, xyz: Any) -> str | None:
    """The surface an item let go of at ``xyz`` (its centre) stands on: the highest one
    under it; None when there is none."""
    under = [sf for sf in kitchen.surfaces.values()
             if sf.rect[0] <= xyz[0] <= sf.rect[1] and sf.rect[2] <= xyz[1] <= sf.rect[3]
             and sf.z <= xyz[2]]
    return max(under, key=lambda sf: sf.z).name if under else None


def not_borrowing_elsewhere(policy: Any, runner: Any, execution: str) -> Any:
    """``policy`` offered no free agent that another running execution still needs: each
    execution simulates a kitchen of its own, and would otherwise borrow a robot for a
    handover that is busy in another one."""
    def without_busy(task: dict, waypoints: Any, current: str, free: list[str],
                     kitchen: Any) -> Any:
        busy = runner.commitments(excluding=execution)[0]
        # nor one taken offline (blocking read: this runs in the simulation's thread)
        busy = {*busy, *runner.offline(free)}
        return policy(task, waypoints, current, [a for a in free if a not in busy], kitchen)
    return without_busy


def simulable(problem: dict, scenario: str, start: Mapping[str, str] | None = None,
              added: Mapping[str, Any] | None = None) -> bool:
    """Whether the simulated kitchen can run ``problem``: its robots are the kitchen's,
    every task names an object of the kitchen (or one of ``added``: :func:`added_objects`)
    and an action, puts it at a place the kitchen has (one of its own, or one the problem
    gives a position for over one of its surfaces), and the kitchen can put the objects its
    tasks move where ``start`` (:func:`start_state`; None: in the box) says they are (an
    added one must have a recorded location). Blocking when some object is out of the box,
    added, or some place is not the kitchen's own (a kitchen is built to try, ~0.1 s): call
    it in a worker thread then."""
    from simulator.layout import scenario_agents
    from simulator.objects import OBJECTS

    robots = set(scenario_agents(scenario))
    items = {*OBJECTS, *(added or {})}
    return (all(r["id"] in robots for r in problem["robots"])
            and all(t.get("object") in items and t.get("action") for t in problem["tasks"])
            and placeable(scenario, start or {}, {t["object"] for t in problem["tasks"]},
                          _places_not_the_kitchens(problem), added))


def _places_not_the_kitchens(problem: dict) -> dict[str, Any]:
    """Where the problem's tasks put their objects, for places the kitchen has no slots
    for: place -> its position in the problem (None when it gives none)."""
    from simulator.manipulation import destination
    from simulator.motion import SURFACE_OF_LOCATION

    places = {destination(t) for t in problem["tasks"]}
    return {p: problem.get("locations", {}).get(p) for p in sorted(places)
            if p not in SURFACE_OF_LOCATION}


def placeable(scenario: str, start: Mapping[str, str], moved: set[str],
              places: Mapping[str, Any] | None = None,
              added: Mapping[str, Any] | None = None) -> bool:
    """Whether ``scenario``'s kitchen, built with the ``added`` objects too, can put the
    ``moved`` objects where ``start`` says (the others are set aside where it cannot; an
    added one must be in ``start``), and has a surface under each of ``places`` (place ->
    position: :func:`simulator.motion.surface_at`): tried in a kitchen of its own, so
    unknown surfaces, crowded ones (no free spot) and items that would not stand count
    alike. Builds none when every object is in the box, none is added and there are no
    such places."""
    from simulator.motion import MotionError, surface_at
    from simulator.placement import IN_BOX, PlacementError, place
    from simulator.world import Kitchen

    added = added or {}
    if not added and all(surface == IN_BOX for surface in start.values()) and not places:
        return True
    nowhere = sorted(set(added) & moved - set(start))
    if nowhere:
        log.info("the %s kitchen cannot run it: %r has no recorded location", scenario,
                 nowhere[0])
        return False
    kitchen = Kitchen(scenario, extra_objects=added)
    try:
        for name, position in (places or {}).items():
            surface_at(kitchen, name, position)
        place(kitchen, start, optional=set(start) - moved)
    except (PlacementError, MotionError) as exc:
        log.info("the %s kitchen cannot run it: %s", scenario, exc)
        return False
    finally:
        kitchen.close()
    return True


async def auto(runner: Any, ex: Any) -> None:
    """:func:`pybullet` when the kitchen can simulate the problem from where the knowledge
    base says its objects are (objects it does not have built from the knowledge base's
    facts: :func:`added_objects`), else the replay."""
    added, unbuilt = await anyio.to_thread.run_sync(added_objects, runner.kb, ex.problem)
    start = await anyio.to_thread.run_sync(start_state, runner.kb, added)
    if not unbuilt and await anyio.to_thread.run_sync(simulable, ex.problem, runner.scenario,
                                                      start, added):
        await _simulate(runner, ex, start, added)
    else:
        if unbuilt:
            log.info("execution %s is replayed: %s", ex.id, _why_unbuilt(unbuilt))
        await replay(runner, ex)


async def _relay(runner: Any, ex: Any, event: dict, doors: Any, refused: dict[str, str],
                 names: Mapping[str, str]) -> None:
    """Relay one simulator event; a real device the task needs (the fridge's door) is driven
    through its adapter as the task starts, and a refusal fails the task. A task done names
    its object's place as its recipe does when the task put it at that place and the kitchen
    found it on the surface that place is (``names``: :func:`surface_names`)."""
    kind, task = event["event"], event.get("task")
    if kind == "task_started":
        # The simulation runs ahead on its own: a task it does that the service refuses
        # (robot offline, task before it refused, door not confirmed) fails as it ends there.
        error = (await runner.refusal(ex, task, [event.get("agent")], refused)
                 or await doors.start(task))
        if error:
            refused[task] = error
        ex.tasks[task].update(state="running", started=datetime.now(timezone.utc))
        ex.emit("task_started", task=task, robot=event.get("agent"), sim_time=event["time"])
    elif kind == "task_finished":
        ex.put_down.pop(task_object(ex, task), None)
        if task not in refused:
            gone = await runner.went_offline(str(event.get("agent") or "").split("+"))
            if gone:
                refused[task] = gone
        ok = event.get("ok") and task not in refused
        error = refused.get(task) or event.get("error", "")
        surface = event.get("surface")
        aimed = problem_task(ex, task).get("surface")
        if ok and aimed == _put_at(problem_task(ex, task)) and names.get(aimed) == surface:
            surface = aimed  # "fridge_shelf" where the kitchen says "fridge"
        await runner.finish(ex, task, "succeeded" if ok else "failed",
                            task_object(ex, task) if ok else None, surface,
                            {"robot": event.get("agent"), "sim_time": event["time"],
                             # where the kitchen found it, unless the service refused it
                             "surface": None if task in refused else surface,
                             "error": error,
                             # the deepest its item or arm went into the furniture, or None
                             "penetration": event.get("penetration")},
                            agents=None if task in refused else event.get("agents"))
        await doors.end(task)
    elif kind == "object_grasped":  # in a hand: a cancel now leaves it where it was
        ex.put_down.pop(event.get("object"), None)
    elif kind in ("object_moved", "handover", "object_disturbed"):
        if kind == "object_moved":
            _note_put_down(ex, event, refused)
        ex.emit(kind, **{k: v for k, v in event.items() if k != "event"})


def _put_at(task: dict) -> str | None:
    """The place the simulated task puts its object at (:func:`simulator.manipulation.
    destination`): only there is the recipe's name for it the right one."""
    from simulator.manipulation import destination

    return destination(task) if task.get("action") else None


def _note_put_down(ex: Any, event: dict, refused: Mapping[str, str]) -> None:
    """A running task's object let go of on a surface (between two agents, or on its place
    before the task's end is seen): a cancel now records it there with the aborted task. It
    used to stay in the box in the knowledge base while the events had it on the table."""
    obj = event.get("object")
    mine = [t for t, p in ex.tasks.items()
            if p["state"] == "running" and task_object(ex, t) == obj]
    if mine and not set(mine) & set(refused) and event.get("surface"):
        ex.put_down[obj] = event["surface"]
    else:
        ex.put_down.pop(obj, None)
