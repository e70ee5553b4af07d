"""The replay executor: an execution follows its schedule's timeline (task starts and
finishes, in schedule order, at the runner's ``time_scale`` simulated seconds per wall
second) without physics. Doors, offline robots and undone predecessors still fail tasks, as
in the simulated kitchen (:mod:`server.sim_executor`)."""
from __future__ import annotations

from datetime import datetime, timezone
from typing import TYPE_CHECKING

import anyio
import anyio.to_thread

from server.execution_record import Execution

if TYPE_CHECKING:
    from server.executions import ExecutionRunner


async def replay(runner: "ExecutionRunner", ex: Execution) -> None:
    """Follow the schedule's timeline: finishes before starts at equal times."""
    tasks = {t["id"]: t for t in ex.problem["tasks"]}
    timeline = sorted([(a["finish"], 0, a) for a in ex.schedule["assignments"]] +
                      [(a["start"], 1, a) for a in ex.schedule["assignments"]],
                      key=lambda e: (e[0], e[1]))
    doors = await anyio.to_thread.run_sync(runner.doors.session, ex.problem)
    refused: dict[str, str] = {}  # task -> why it was not done
    origin = anyio.current_time()
    try:
        for sim_time, is_start, a in timeline:
            await anyio.sleep_until(origin + sim_time / runner.time_scale)
            progress = ex.tasks[a["task"]]
            if is_start:
                error = (await runner.refusal(ex, a["task"], [a["robot"]], refused)
                         or await doors.start(a["task"]))
                progress.update(state="running", started=datetime.now(timezone.utc))
                ex.emit("task_started", task=a["task"], robot=a["robot"], sim_time=sim_time)
                if error:  # robot offline, task before it not done, door not confirmed
                    refused[a["task"]] = error
                    await runner.finish(ex, a["task"], "failed", None, None,
                                        {"robot": a["robot"], "sim_time": sim_time,
                                         "error": error})
            elif progress["state"] == "running":
                error = await runner.went_offline([a["robot"]])
                if error:
                    refused[a["task"]] = error
                await runner.finish(ex, a["task"], "failed" if error else "succeeded",
                                    None if error else tasks[a["task"]].get("object"),
                                    tasks[a["task"]].get("surface"),
                                    {"robot": a["robot"], "sim_time": sim_time,
                                     **({"error": error} if error else {})})
                await doors.end(a["task"])
    finally:
        with anyio.CancelScope(shield=True):
            await doors.close()
