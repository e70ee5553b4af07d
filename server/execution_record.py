"""One execution's live record (:class:`Execution`), saved at every event and restored
after a restart, and the names its tasks and actions are kept under in the knowledge base.
:class:`server.executions.ExecutionRunner` runs executions; this module only holds them."""
from __future__ import annotations

from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any

import anyio

from server.records import RecordStore

TERMINAL = ("succeeded", "failed", "cancelled", "interrupted")


class ExecutionRefused(Exception):
    """An executor cannot run the execution (the simulated kitchen has no such object, say);
    the message says why, to the user: it ends the execution as its ``detail``."""


@dataclass
class Execution:
    """One execution's live record; ``events`` is its whole stream so far."""

    id: str
    request: str
    recipe: str
    schedule: dict
    problem: dict
    status: str = "running"
    tasks: dict[str, dict] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)
    scope: anyio.CancelScope | None = None
    store: RecordStore | None = None
    put_down: dict[str, str] = field(default_factory=dict)  # object -> surface, mid-task
    _wake: anyio.Event = field(default_factory=anyio.Event)

    def emit(self, kind: str, **data: Any) -> None:
        self.events.append({"seq": len(self.events), "type": kind,
                            "at": datetime.now(timezone.utc).isoformat(), **data})
        self.save()
        self._wake.set()
        self._wake = anyio.Event()

    def save(self) -> None:
        """Keep the record as it is now (a no-op without a store)."""
        if self.store is not None:
            self.store.put("execution", self.id, {**self.view(), "problem": self.problem,
                                                  "events": self.events})

    @classmethod
    def restored(cls, doc: dict, store: RecordStore | None,
                 recorded: Callable[["Execution", str], dict | None] = lambda ex, task: None
                 ) -> "Execution":
        """A saved record, back after a restart. Not ended then = the process died during
        it: ``interrupted``, and so are its running tasks (pending ones ``cancelled``) but
        those whose end the knowledge base has: ``recorded(execution, task)`` gives that
        action (:func:`ontology.state.actions`' dict) or None. Such a task died between
        its action's write and the record's save; it gets the action's outcome and a
        ``task_finished`` event marked ``recovered``, as the knowledge base says it ended."""
        ex = cls(id=doc["id"], request=doc["request"], recipe=doc["recipe"],
                 schedule=doc["schedule"], problem=doc.get("problem", {}), status=doc["status"],
                 tasks=doc["tasks"], events=doc["events"], store=store)
        if ex.status not in TERMINAL:
            for task, progress in ex.tasks.items():
                progress.pop("finishing", None)
                action = recorded(ex, task) if progress["state"] == "running" else None
                if action is not None:
                    progress.update(state=action["outcome"], finished=action["end"])
                    ex.emit("task_finished", task=task, robot=action["performer"],
                            outcome=action["outcome"], recovered=True)
                elif progress["state"] in ("running", "pending"):
                    progress["state"] = ("interrupted" if progress["state"] == "running"
                                         else "cancelled")
            ex.status = "interrupted"
            ex.emit("execution_finished", status="interrupted")
        return ex

    async def stream(self) -> AsyncIterator[dict]:
        """Every event from the first, then live ones until the execution ends."""
        seen = 0
        while True:
            wake = self._wake
            while seen < len(self.events):
                yield self.events[seen]
                seen += 1
            if self.status in TERMINAL:
                return
            await wake.wait()

    def view(self) -> dict:
        return {"id": self.id, "request": self.request, "recipe": self.recipe,
                "status": self.status, "tasks": self.tasks, "schedule": self.schedule}


def action_name(execution: str, task: str) -> str:
    """The local name of the action that ``execution``'s ``task`` is kept as: one per task
    and execution, so that a restart can tell whether a task's end was kept."""
    return f"action_{execution}_task_{task}"


def problem_task(ex: Execution, task: str) -> dict:
    """``ex``'s ``task`` as its problem gives it ({} if it does not)."""
    return next((t for t in ex.problem.get("tasks", []) if t["id"] == task), {})


def task_object(ex: Execution, task: str) -> str | None:
    """The object ``ex``'s ``task`` moves, if it says."""
    return problem_task(ex, task).get("object")


def task_id(ex: Execution, task: str) -> str:
    """The id of the recipe task that ``ex``'s ``task`` stands for."""
    return f"{ex.recipe}.task_{task}"
