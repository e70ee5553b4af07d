"""Executions of planned service requests, with live progress (paper §3: the service module
hands the schedule to execution and follows it).

An :class:`ExecutionRunner` (a lifespan startable, on ``app.state.executions``) runs each
execution as a task of its own, so several overlap in time. Two executors (setting
``executor``): ``"replay"`` follows the schedule's timeline without physics
(:mod:`server.replay_executor`); ``"pybullet"`` runs it in the simulated kitchen
(:mod:`server.sim_executor`), where a task can fail. An execution's record is
:class:`server.execution_record.Execution`.

Every finished task is kept in the knowledge base as an action (task, performer, from when to
when, outcome: KnowRob's episodic memory) and its object's new location as a state event, at
the wall-clock times they happened. Cancelling stops the execution at once: running tasks are
recorded as ``aborted``, and an object one of them had put down (on the table between two
agents, say) where it was put; nothing else is written. A task whose robot is offline when it is due
(or whose task before it was not done) fails without being done, one whose robot goes offline
while it runs fails as it ends: its object stays where the state had it.

Each execution (status, per-task progress, schedule, events) is saved to the runner's
:class:`server.records.RecordStore` at every event, after the knowledge-base writes that event
reports; a restart lists them again. One that was running when the process died comes back
``interrupted`` (its running tasks too, but for a task whose action the knowledge base kept
just before the crash: it gets that action's outcome), with a final ``execution_finished``
event.
"""
from __future__ import annotations

import logging
import uuid
from collections.abc import Awaitable, Callable, Iterable, Mapping
from contextlib import AsyncExitStack
from datetime import datetime, timezone
from typing import Any

import anyio
import anyio.abc
import anyio.to_thread

from ontology import KnowledgeError
from ontology import state as kb_state
from ontology import terms
from server.execution_devices import DoorKeeper
from server.execution_record import (TERMINAL, Execution, ExecutionRefused, action_name,
                                     problem_task, task_id, task_object)
from server.records import RecordStore
from server.replay_executor import replay

log = logging.getLogger("server.executions")


Executor = Callable[["ExecutionRunner", Execution], Awaitable[None]]


def executor_for(name: str) -> Executor:
    """``"replay"`` (:func:`replay`), ``"pybullet"`` (:func:`server.sim_executor.pybullet`) or
    ``"auto"`` (:func:`server.sim_executor.auto`: pybullet where the kitchen can simulate)."""
    if name == "replay":
        return replay
    from server import sim_executor
    return {"pybullet": sim_executor.pybullet, "auto": sim_executor.auto}[name]


class ExecutionRunner:
    """Runs executions for the app's lifetime; stopping it cancels those still running."""

    def __init__(self, kb: Any, time_scale: float, executor: Executor = replay,
                 scenario: str = "kitchen-sim1", store: RecordStore | None = None,
                 devices: Callable[[], Any] = lambda: None) -> None:
        self.kb = kb
        self.store = store
        self.doors = DoorKeeper(kb, devices)  # doors that tasks inside devices need open
        self.time_scale = time_scale
        self.executor = executor
        self.scenario = scenario  # the simulated kitchen the pybullet executor builds
        self.executions: dict[str, Execution] = {}
        self._stack: AsyncExitStack | None = None
        self._tg: anyio.abc.TaskGroup | None = None
        # Held from reading commitments() to begin(): two requests arriving together must
        # not both plan with the same free robot.
        self.admission = anyio.Lock()

    def commitments(self, excluding: str | None = None) -> tuple[dict[str, str], dict[str, str]]:
        """What running executions (but ``excluding``) still need: ``(robots, objects)``,
        each robot or object with a task pending or running mapped to the execution that has
        it. A robot whose tasks there are all done is free again while its execution goes on.
        Safe to call from a simulator's thread (it only reads)."""
        robots: dict[str, str] = {}
        objects: dict[str, str] = {}
        for ex in list(self.executions.values()):
            if ex.status in TERMINAL or ex.id == excluding:
                continue
            moves = {t["id"]: t.get("object") for t in ex.problem.get("tasks", [])}
            for task, progress in list(ex.tasks.items()):
                if progress["state"] in ("pending", "running"):
                    robots.setdefault(progress["robot"], ex.id)
                    if moves.get(task):
                        objects.setdefault(moves[task], ex.id)
        return robots, objects

    def needing(self, kind: str, ident: str) -> str | None:
        """The running execution that still needs ``kind`` (a knowledge-base resource kind)
        ``ident``: its recipe; the robot or object of a task pending or running; the surface
        such a task puts its object on. None when none does."""
        robots, objects = self.commitments()
        if kind in ("actor", "object"):
            return (robots if kind == "actor" else objects).get(ident)
        for ex in list(self.executions.values()):
            if ex.status in TERMINAL:
                continue
            if kind == "recipe" and ex.recipe == ident:
                return ex.id
            if kind == "surface" and any(
                    t.get("surface") == ident
                    and ex.tasks.get(t["id"], {}).get("state") in ("pending", "running")
                    for t in ex.problem.get("tasks", [])):
                return ex.id
        return None

    async def start(self) -> None:
        if self.store is not None:
            for doc in self.store.all("execution"):
                ex = await anyio.to_thread.run_sync(Execution.restored, doc, self.store,
                                                    self._recorded)
                self.executions[doc["id"]] = ex
        self._stack = AsyncExitStack()
        self._tg = await self._stack.enter_async_context(anyio.create_task_group())

    async def stop(self) -> None:
        if self._tg is not None:
            for ex in self.executions.values():
                if ex.scope is not None:
                    ex.scope.cancel()
            await self._stack.aclose()
            self._tg = None

    def begin(self, request: dict, execution_id: str | None = None) -> Execution:
        """Start executing a planned request (as ``execution_id``, default a new id);
        returns at once."""
        assert self._tg is not None, "the runner is not started"
        ex = Execution(id=execution_id or uuid.uuid4().hex, request=request["id"],
                       recipe=request["recipe"],
                       schedule=request["schedule"], problem=request["problem"],
                       store=self.store)
        for a in request["schedule"]["assignments"]:
            ex.tasks[a["task"]] = {"robot": a["robot"], "state": "pending",
                                   "planned_start": a["start"], "planned_finish": a["finish"]}
        # The scope exists before its task runs: a cancel (or the service stopping) right
        # after the request must stop it too; it used to find no scope, answer 409 "already
        # ended" and let the whole schedule run on (and shutdown wait for it).
        ex.scope = anyio.CancelScope()
        self.executions[ex.id] = ex
        ex.emit("execution_started", request=ex.request, recipe=ex.recipe)
        self._tg.start_soon(self._run, ex)
        return ex

    def offline(self, robots: Iterable[str]) -> list[str]:
        """Which of ``robots`` the knowledge base has unavailable now (taken offline, or a
        device that dropped off). Blocking: call it in a worker thread."""
        if self.kb is None:
            return []
        actors = kb_state.state(self.kb)["actors"]
        return sorted({r for r in robots if actors.get(r) is False})

    async def refusal(self, ex: Execution, task: str, robots: Iterable[str],
                      refused: Mapping[str, str]) -> str:
        """Why ``task`` must not be done now ("" when it may): a task before it was not
        done (``refused``: task -> why), or one of its ``robots`` is offline (an actor taken
        out of service used to go on with its tasks)."""
        before = sorted(p for p in problem_task(ex, task).get("predecessors", [])
                        if p in refused)
        if before:
            return f"task {before[0]} before it was not done"
        gone = await anyio.to_thread.run_sync(self.offline, list(robots))
        return f"{', '.join(gone)} {'is' if len(gone) == 1 else 'are'} offline" if gone else ""

    async def went_offline(self, robots: Iterable[str]) -> str:
        """Why a task of ``robots`` ending now is not known to be done ("" if it is)."""
        gone = await anyio.to_thread.run_sync(self.offline, list(robots))
        return f"{', '.join(gone)} went offline while it ran" if gone else ""

    def cancel(self, ex: Execution) -> bool:
        """Ask a running execution to stop; False when it had already ended."""
        if ex.status in TERMINAL or ex.scope is None:
            return False
        ex.scope.cancel()
        return True

    async def _run(self, ex: Execution) -> None:
        with ex.scope:
            try:
                await self.executor(self, ex)
            except anyio.get_cancelled_exc_class():
                with anyio.CancelScope(shield=True):
                    await self._abort(ex)
                raise
            except Exception as exc:  # the execution failed; the service goes on
                # its recipe or robot deleted meanwhile, or the kitchen cannot run it: said
                if isinstance(exc, (KnowledgeError, ExecutionRefused)):
                    log.warning("execution %s failed: %s", ex.id, exc)
                else:
                    log.exception("execution %s failed", ex.id)
                detail = {"detail": str(exc) or type(exc).__name__}
                # its tasks end too (they used to stay running in a failed execution)
                with anyio.CancelScope(shield=True):
                    await self._end_tasks(ex)
                ex.status = "failed"
                ex.emit("execution_finished", status="failed", reason=type(exc).__name__,
                        **detail)
                return
            failed = sorted(t for t, p in ex.tasks.items() if p["state"] != "succeeded")
            ex.status = "failed" if failed else "succeeded"
            ex.emit("execution_finished", status=ex.status, failed_tasks=failed)

    async def finish(self, ex: Execution, task: str, outcome: str, obj: str | None,
                     surface: str | None, event: dict[str, Any],
                     agents: list[str] | None = None) -> None:
        """A task ended: record it in the knowledge base (:meth:`record`), *then* show it as
        ended (progress and a ``task_finished`` event with ``event``'s fields, saved). So a
        task shown or saved as ended is in the knowledge base, also after a crash.
        ``agents``: who did it, in order, when the suitability stage shared it (M1, then
        CAPDI); each is kept as a performer, and the progress lists them."""
        progress = ex.tasks[task]
        if agents and agents != [progress["robot"]]:
            progress["agents"] = list(agents)
        if outcome != "succeeded" and event.get("error"):
            progress["error"] = str(event["error"])
        # "finishing" until recorded: a cancel meanwhile must not record it again as aborted.
        progress.update(finished=datetime.now(timezone.utc), finishing=outcome)
        try:
            await self.record(ex, task, progress, outcome, obj, surface)
        except Exception:  # not recorded (a cancel, by contrast, waits for the write)
            progress.pop("finishing")
            raise
        progress["state"] = progress.pop("finishing")
        ex.emit("task_finished", **{"task": task, **event, "outcome": outcome})

    async def _abort(self, ex: Execution) -> None:
        await self._end_tasks(ex)
        ex.status = "cancelled"
        ex.emit("execution_finished", status="cancelled")

    async def _end_tasks(self, ex: Execution) -> None:
        """The execution stops: running tasks are aborted (kept so in the knowledge base when
        it still has their task and robot), pending ones cancelled."""
        for task, progress in ex.tasks.items():
            if "finishing" in progress:  # its end was recorded while the cancel came
                progress["state"] = progress.pop("finishing")
            elif progress["state"] == "running":
                progress.update(state="aborted", finished=datetime.now(timezone.utc))
                obj = task_object(ex, task)
                try:
                    await self.record(ex, task, progress, "aborted", obj, ex.put_down.get(obj))
                except KnowledgeError as exc:
                    log.warning("execution %s: task %s not kept as aborted: %s", ex.id, task,
                                exc)
            elif progress["state"] == "pending":
                progress["state"] = "cancelled"

    def _recorded(self, ex: Execution, task: str) -> dict | None:
        """The action ``ex``'s ``task`` was kept as by :meth:`record`, or None."""
        name = str(terms.individual(action_name(ex.id, task)))
        kept = kb_state.actions(self.kb, task=task_id(ex, task))
        return next((a for a in kept if a["action"] == name), None)

    async def record(self, ex: Execution, task: str, progress: dict, outcome: str,
                     obj: str | None = None, surface: str | None = None) -> None:
        """Keep the task as an action; when given, the object's new location (on
        ``surface``). A location the knowledge base refuses is logged, not fatal: the
        action itself is kept. Both land in one transaction: a kill -9 between them left the
        action (the task done, says SPARQL) without the object's move (and the execution
        record, saved after, showed the task unfinished)."""
        def write() -> None:
            with self.kb.transaction():
                write_both()

        def write_both() -> None:
            kb_state.record_action(self.kb, task_id(ex, task),
                                   progress.get("agents") or progress["robot"],
                                   progress.get("started") or progress["finished"],
                                   progress["finished"], outcome,
                                   ident=action_name(ex.id, task))
            if obj and surface:
                try:
                    # "inside" the fridge or the box, "on" a shelf (state.default_relation)
                    kb_state.record_event(self.kb, obj, "location", surface,
                                          at=progress["finished"])
                except KnowledgeError as exc:
                    log.warning("execution %s: location of %s not recorded: %s", ex.id, obj, exc)
        await anyio.to_thread.run_sync(write)


def startable(app: Any) -> ExecutionRunner:
    settings = app.state.settings
    runner = ExecutionRunner(app.state.kb, settings.execution_time_scale,
                             executor_for(settings.executor), settings.simulator_scenario,
                             store=app.state.records,
                             devices=lambda: getattr(app.state, "devices", None))
    app.state.executions = runner
    return runner
