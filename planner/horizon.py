"""The time horizon: a bound on every time of a schedule. Validation keeps it a finite float;
exact mode checks it fits CP-SAT's integer milliseconds."""
from __future__ import annotations

import math

from planner.limits import Err
from planner.model import Robot, Task


def longest_distance(locations: dict[str, tuple[float, ...]]) -> float:
    """The bounding box's diagonal: no travel is longer (mixed 2-D / 3-D pairs are measured
    in the plane, which is no longer)."""
    coords = list(locations.values())
    span = [max((c[j] for c in coords if len(c) > j), default=0.0)
            - min((c[j] for c in coords if len(c) > j), default=0.0) for j in range(3)]
    return math.hypot(*span)


def time_horizon(latest_release: float, hop: float, longest_durations: list[float]) -> float:
    """Every time of a schedule is the latest release (or travel from a start location) plus
    durations and travel along a chain of distinct tasks: this sum, with each task's longest
    duration and the longest travel hop, bounds them all."""
    return latest_release + hop + sum(d + hop for d in longest_durations)


def check_horizon(locations: dict, robots: list[Robot], tasks: list[Task], err: Err) -> None:
    """The :func:`time_horizon` must stay a finite float (each number may be finite while
    their sum is not)."""
    longest = longest_distance(locations)
    hop = 0.0
    for k, r in enumerate(robots):
        if r.mobile:
            if not math.isfinite(longest / r.speed):
                err(["robots", k, "speed"],
                    f"travel times of robot {r.id!r} overflow: distances / speed {r.speed} "
                    f"exceed the float range")
                return
            hop = max(hop, longest / r.speed)
    total = time_horizon(max([0.0] + [t.release for t in tasks]), hop,
                         [max([t.duration, *t.durations.values()]) for t in tasks])
    if not math.isfinite(total):
        err(["tasks"], "durations, releases and travel times add up past the float range "
                       "(about 1.8e308 s); use smaller numbers")
