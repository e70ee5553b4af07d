"""What an execution in the simulated kitchen measured: per task (:class:`TaskRecord`: when it
started and finished, by whom, where its object ended and how upright, the handover points)
and for the whole run (:class:`ExecutionResult`), as plain data; and the error a schedule that
does not fit the problem or the kitchen raises. No pybullet here: the service reads these."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


class ExecutionError(ValueError):
    """The schedule does not fit the problem or the kitchen (names the offending field)."""


@dataclass
class TaskRecord:
    task: str
    object: str
    agents: list[str]
    planned_start: float
    planned_finish: float
    start: float | None = None
    finish: float | None = None
    target_surface: str = ""
    final_surface: str | None = None
    final_tilt: float | None = None  # degrees from upright where the item ended
    ok: bool = False
    error: str = ""
    handover_points: list[list[float]] = field(default_factory=list)
    handover_times: list[float] = field(default_factory=list)  # when each point is let go
    notes: list[str] = field(default_factory=list)
    # the deepest its held item or arms went into the furniture on the way, or None
    # (:mod:`simulator.penetration`): depth (m), part, by (item or agent link), time, and
    # the deepest of each (by, part) in contacts
    penetration: dict | None = None

    def to_dict(self) -> dict:
        return {"task": self.task, "object": self.object, "agents": list(self.agents),
                "agent": "+".join(self.agents),
                "planned_start": self.planned_start, "planned_finish": self.planned_finish,
                "start": rounded(self.start), "finish": rounded(self.finish),
                "target_surface": self.target_surface, "final_surface": self.final_surface,
                "final_tilt": rounded(self.final_tilt), "ok": self.ok, "error": self.error,
                "handover_points": self.handover_points,
                "handover_times": list(self.handover_times), "notes": list(self.notes),
                "penetration": _copy(self.penetration)}


def _copy(pen: dict | None) -> dict | None:
    return None if pen is None else {**pen, "contacts": [dict(c) for c in pen["contacts"]]}


def describe_penetration(pen: dict) -> str:
    """One line for a record's ``penetration``: how deep, into which part, what went in,
    when; then the others (what went how deep into which part)."""
    others = [f"{c['by']} {c['depth'] * 100:.1f} cm into the {c['part']}"
              for c in pen.get("contacts", [])[1:]]
    also = f"; also {', '.join(others)}" if others else ""
    return (f"{pen['by']} went {pen['depth'] * 100:.1f} cm into the {pen['part']} at "
            f"{pen['time']:.1f} s{also}")


def rounded(x: float | None) -> float | None:
    """To 0.1 ms or 0.1 mm: what the records report."""
    return None if x is None else round(x, 4)


def xyz(v: Any) -> list[float]:
    """A point as a rounded list (JSON)."""
    return [round(float(c), 4) for c in v]


@dataclass
class ExecutionResult:
    scenario: str
    records: dict[str, TaskRecord]
    makespan: float
    steps: int
    objects: dict[str, str | None]     # object -> surface it rests on at the end
    # items knocked while nobody held them: time, object, from, position, tasks running
    disturbances: list[dict] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.records.values())

    def to_dict(self) -> dict:
        order = sorted(self.records.values(), key=lambda r: (r.start or 0.0, r.task))
        return {"scenario": self.scenario, "makespan": round(self.makespan, 4), "ok": self.ok,
                "steps": self.steps, "objects": dict(self.objects),
                "disturbances": [dict(d) for d in self.disturbances],
                "tasks": [r.to_dict() for r in order]}
