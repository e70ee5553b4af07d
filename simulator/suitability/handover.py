"""Allocate-then-decompose: split a running task's trajectory among agents by suitability.

Paper section 4.3: "The action will switch to the free agent with the maximum suitability in
the workspace map from a predefined trajectory of the actual action. Since performing this
process can lead to excessive segmentation and transfer of tasks between agents, a hysteresis
factor is introduced in the allocation change algorithm."
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import cache

import numpy as np

from .grid import SuitabilityError

Segments = list[tuple[str, int, int]]
PhiAt = Callable[[str, np.ndarray], np.ndarray]
CanHandOver = Callable[[int, str, str], bool]


def split_by_suitability(waypoints: np.ndarray, current_agent: str, free_agents: Sequence[str],
                         phi_at: PhiAt, hysteresis: float,
                         can_hand_over: CanHandOver | None = None) -> Segments:
    """Consecutive segments ``(agent, first_index, last_index)`` covering all waypoints.

    Walking the trajectory, the holder hands the object to the agent of maximum Φ among the
    others (the free agents and any earlier holder, now free) at waypoint i when that Φ exceeds
    the holder's by more than ``hysteresis``. The handover waypoint ends one segment and starts
    the next (both agents are there). Independently of the margin, the holder hands over at its
    last reachable waypoint (Φ = 0 at the next one), or wherever it cannot reach, to the best
    agent reaching that waypoint.
    A switch at waypoint 0 just replaces the allocated agent. ``phi_at(agent, waypoints)`` gives
    an agent's Φ at the waypoints (0 where unreachable). ``can_hand_over(i, giver, taker)``, if
    given, restricts handovers at waypoints i > 0 to those where it is true (e.g. both agents
    reach the surface under the waypoint, where the object is put down); elsewhere the holder
    keeps the object, except that a stranded holder hands over at the last allowed waypoint
    behind it (since its segment start). A taker must be able to finish: reach the goal, or a
    later allowed handover point to an agent that reaches it. Cost O(N² · A²) for N
    waypoints, A agents in the worst case (the lookahead, memoised), plus the predicate's calls.
    """
    points = np.asarray(waypoints, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise SuitabilityError(f"waypoints: expected a non-empty (N, 3) array, got shape {points.shape}")
    if hysteresis < 0:
        raise SuitabilityError(f"hysteresis must be >= 0, got {hysteresis}")
    agents = [current_agent] + [a for a in dict.fromkeys(free_agents) if a != current_agent]
    phis = {a: np.asarray(phi_at(a, points), dtype=float).reshape(len(points)) for a in agents}
    holder, first = current_agent, 0
    segments: Segments = []
    last = len(points) - 1

    def allowed(j: int, giver: str, taker: str) -> bool:
        return can_hand_over is None or can_hand_over(j, giver, taker)

    @cache
    def finishes(agent: str, i: int) -> bool:
        """Holding the object from waypoint i, the agent reaches the goal or a later allowed
        handover point to another agent that does (one step of lookahead: a taker must not
        strand the object where nobody can take it on)."""
        return phis[agent][last] > 0 or any(
            phis[agent][j] > 0 and phis[other][j] > 0 and phis[other][last] > 0
            and allowed(j, agent, other)
            for j in range(i + 1, last) for other in agents if other != agent)

    # No switch at the goal itself (i > 0): the object has arrived, a new agent would only
    # add a zero-length segment.
    for i in range(len(points) if len(points) == 1 else last):
        reaching = [a for a in agents if a != holder and phis[a][i] > 0]
        viable = [a for a in reaching if finishes(a, i)]
        # ties: the earlier-listed agent
        best = max(viable, key=lambda a: phis[a][i]) if viable else None
        gain = best is not None and phis[best][i] > phis[holder][i] + hysteresis
        stranded = bool(reaching) and (
            phis[holder][i] == 0 or (i + 1 < len(points) and phis[holder][i + 1] == 0))
        if not gain and not (stranded and best is not None):
            continue
        at: int | None = i
        if i > 0 and not allowed(i, holder, best):
            # the holder cannot go on: hand over at the last allowed point behind it
            at = None if not stranded else next(
                (j for j in range(i - 1, first, -1)
                 if phis[best][j] > 0 and allowed(j, holder, best)), None)
        if at is not None:
            if at > first:
                segments.append((holder, first, at))
            holder, first = best, at
    segments.append((holder, first, len(points) - 1))
    return segments


def count_handovers(segments: Segments) -> int:
    """Number of changes of hands in a split."""
    return len(segments) - 1
