"""The planning problem's data types: robots with capabilities and reach, tasks with
precedence, and the problem with the indices every method uses.

The JSON form is a public contract (``problem.schema.json``). ``Problem.from_dict``
checks everything before any planning work (``planner.parse``) and raises one
``ProblemError`` listing every offending field; a ``Problem`` that exists is therefore
always plannable (up to deadlines, which only planning can decide).

Paper, section 4.2: a robot can do a task when it has the task's capability; here it must
also reach the task's location (no ``reach``: everywhere).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

from planner.precedence import topological

# Fields that carry no planning meaning but must survive a round trip (the simulator reads
# ``object``/``surface``/``action``; the web page reads ``kind``/``base``).
TASK_METADATA = ("name", "type", "action", "object", "surface", "meta")
ROBOT_METADATA = ("name", "kind", "base", "meta")
PROBLEM_METADATA = ("name", "description", "meta")
# A task finishing within this of its deadline is on time (0.1 + 0.2 > 0.3 in floats); every
# method and the schedule check count lateness alike.
DEADLINE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Robot:
    id: str
    capabilities: tuple[str, ...]
    location: str
    speed: float = 0.0  # m/s; 0 means fixed: it never travels
    reach: tuple[str, ...] | None = None  # None: reaches every location
    metadata: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def mobile(self) -> bool:
        return self.speed > 0


@dataclass(frozen=True)
class Task:
    id: str
    capability: str
    duration: float
    location: str
    predecessors: tuple[str, ...] = ()
    durations: dict[str, float] = field(default_factory=dict, compare=False)  # per robot
    release: float = 0.0  # earliest start
    deadline: float | None = None  # latest finish
    metadata: dict[str, Any] = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class Problem:
    locations: dict[str, tuple[float, ...]]
    robots: tuple[Robot, ...]
    tasks: tuple[Task, ...]
    metadata: dict[str, Any] = field(default_factory=dict, compare=False)

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Any) -> "Problem":
        """Validate ``data`` (the JSON form) and build a problem; raise ``ProblemError``."""
        from planner.parse import parse_problem  # here: parse builds Problems (import cycle)
        return parse_problem(data)

    def to_dict(self) -> dict:
        out: dict[str, Any] = dict(self.metadata)
        out["locations"] = {name: list(xyz) for name, xyz in self.locations.items()}
        out["robots"] = []
        for r in self.robots:
            d: dict[str, Any] = {"id": r.id, "capabilities": list(r.capabilities),
                                 "location": r.location, "speed": r.speed}
            if r.reach is not None:
                d["reach"] = list(r.reach)
            d.update(r.metadata)
            out["robots"].append(d)
        out["tasks"] = []
        for t in self.tasks:
            d = {"id": t.id, "capability": t.capability, "duration": t.duration,
                 "location": t.location, "predecessors": list(t.predecessors)}
            if t.durations:
                d["durations"] = dict(t.durations)
            if t.release:
                d["release"] = t.release
            if t.deadline is not None:
                d["deadline"] = t.deadline
            d.update(t.metadata)
            out["tasks"].append(d)
        return out

    # -- derived data used by every method (indices, not ids, for speed) ----------------
    @cached_property
    def task_index(self) -> dict[str, int]:
        return {t.id: i for i, t in enumerate(self.tasks)}

    @cached_property
    def robot_index(self) -> dict[str, int]:
        return {r.id: i for i, r in enumerate(self.robots)}

    @cached_property
    def preds(self) -> list[list[int]]:
        ix = self.task_index
        return [[ix[p] for p in t.predecessors] for t in self.tasks]

    @cached_property
    def succs(self) -> list[list[int]]:
        out: list[list[int]] = [[] for _ in self.tasks]
        for j, ps in enumerate(self.preds):
            for i in ps:
                out[i].append(j)
        return out

    @cached_property
    def capable(self) -> list[list[int]]:
        """``capable[t]``: indices of the robots that can do task ``t`` (capability + reach)."""
        return [[k for k, r in enumerate(self.robots) if can_do(r, t)] for t in self.tasks]

    @cached_property
    def durations(self) -> list[dict[int, float]]:
        """``durations[t][k]``: how long robot ``k`` takes for task ``t`` (capable robots only)."""
        out = []
        for i, t in enumerate(self.tasks):
            out.append({k: float(t.durations.get(self.robots[k].id, t.duration))
                        for k in self.capable[i]})
        return out

    @cached_property
    def topological_order(self) -> list[int]:
        order = topological(len(self.tasks), self.preds)
        assert order is not None  # from_dict rejects cycles
        return order

    def travel(self, k: int, a: str, b: str) -> float:
        """Travel time of robot ``k`` between locations ``a`` and ``b`` (0 for fixed robots)."""
        robot = self.robots[k]
        if not robot.mobile or a == b:
            return 0.0
        p, q = self.locations[a], self.locations[b]
        if self._mixed_dimensions:  # one metric for all pairs: the plane (see TravelTable)
            p, q = p[:2], q[:2]
        return math.dist(p, q) / robot.speed

    @cached_property
    def _mixed_dimensions(self) -> bool:
        return len({len(c) for c in self.locations.values()}) > 1


def can_do(robot: Robot, task: Task) -> bool:
    """Capability check first (paper 4.2), then reach."""
    return task.capability in robot.capabilities and (
        robot.reach is None or task.location in robot.reach)
