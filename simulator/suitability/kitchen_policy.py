"""The handover policy the executor runs in the kitchen (paper section 4.3, allocate-then-
decompose; section 5's two cases): Φ along the task's planned trajectory from the
configurations the agents really take there, split points only where both agents reach.

The item changes hands by being put down on the table, so over the table each waypoint is
evaluated where the item would rest below it (:func:`simulator.manipulation.handover_point`),
elsewhere at the waypoint; every STRIDE-th waypoint. For each candidate agent (the assigned
one and the free ones) and each such point, IK at the grasp orientation there
(:func:`simulator.manipulation.reach_config`, the reach test the executor itself uses, seeded
by the previous solution) gives the configuration; p3 is the Jacobian's σ_min in it and p6 the
wrist torque of the item in it, p2/p5 time and shake of the motion from where the agent stands
(:func:`~simulator.suitability.phi.phi_from_configs`). No reach map is needed, so a cold start
costs only these IKs. A handover is allowed at a point only when it is on the table, both
agents reach it, it is clear of the other items and not at the pick or the place itself.
Cost per task: O(A · N / STRIDE) IK solves for A agents and N waypoints (a mobile agent: up
to one per base pose within DRIVE_STEP where it does not reach).
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from simulator import clearance
from simulator.layout import scenario_data
from simulator.manipulation import handover_point, reach_config, reaches
from simulator.motion import MotionError
from simulator.robot_models import kitchen_mounts

from .agents import ITEMS
from .grid import SuitabilityError
from .handover import Segments, split_by_suitability
from .phi import CarriedObject, PlacedAgent, phi_from_configs

# The paper gives no value. 0.05 of Φ (~0.3 of one p_i) keeps only clear gains. In the two
# full scenarios 0 gives the same handovers; where more agents are free (the tomato's branch
# alone: 3 handovers at 0, 2 at 0.05) and on noisy Φ, 0 gives more
# (tests/test_suitability_run.py, tests/test_suitability_kitchen.py).
DEFAULT_HYSTERESIS = 0.05
STRIDE = 3          # Φ at every 3rd waypoint (~6 cm apart): a third of the IK solves
MIN_CARRY = 0.03    # m: a handover point this close to the pick or the place moves nothing
CLEAR_OF_ITEMS = 0.12  # m (xy) from any other resting item to a handover point
DRIVE_STEP = 0.3    # m of path CAPDI may drive between two evaluated waypoints (bounds the search)
PLACE_TOLERANCE = 0.008  # m (xy): a put-down item rests within this of its aim (settling, slip)
_TOLERANCE_OFFSETS = [np.zeros(3)] + [PLACE_TOLERANCE * np.array([np.cos(a), np.sin(a), 0.0])
                                      for a in np.arange(4) * np.pi / 2]


def trajectory_configs(kitchen: Any, agent: str, waypoints: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(reached (N,), q (N, n), bases (N, 4))``: the IK configuration (grasp orientation) and
    arm-base pose (x, y, z, yaw) at each waypoint; unreached waypoints keep the previous
    values (waypoint 0: the agent's current configuration and base). A mobile agent searches
    its base from the previous waypoint's, at most DRIVE_STEP away once it holds the item
    (it follows the item; the first waypoint may be anywhere on its path). The world is left
    as it was."""
    mount = kitchen.mounts[agent]
    n = len(waypoints)
    reached = np.zeros(n, dtype=bool)
    q = np.tile(kitchen.arm_q(agent), (n, 1))
    bases = np.tile([*kitchen.base_xyz[agent], mount.base_yaw], (n, 1))
    saved = kitchen.base_xyz[agent]
    seed = None
    waypoints = np.asarray(waypoints, dtype=float)
    try:
        for i, wp in enumerate(waypoints):
            if i > 0 and not reached[i - 1] and np.array_equal(wp, waypoints[i - 1]):
                # the same search from the same seed and base as the previous waypoint's,
                # which failed (points under a vertical stretch share their put-down point)
                continue
            found = reach_config(kitchen, agent, wp, seed=seed,
                                 within=DRIVE_STEP if reached.any() else np.inf)
            if found is not None:
                reached[i], seed = True, found[0]
                q[i:], bases[i:, :3] = found[0], found[1]
                if mount.mobile:
                    kitchen.set_base(agent, tuple(found[1]))
    finally:
        if mount.mobile:
            kitchen.set_base(agent, saved)
    return reached, q, bases


def _put_down(kitchen: Any, obj: str, xyz: np.ndarray) -> np.ndarray | None:
    try:
        return handover_point(kitchen, obj, xyz)
    except MotionError:
        return None


def _added_item(kitchen: Any, name: Any) -> CarriedObject:
    """An item the kitchen was built with beyond Table 3's (a user's object), or
    SuitabilityError naming it."""
    spec = getattr(kitchen, "specs", {}).get(name)
    if spec is None:
        raise SuitabilityError(f"task object: unknown item {name!r}; known: {sorted(ITEMS)}")
    return CarriedObject(name, spec.mass, spec.width)


def kitchen_handover_policy(scenario: str = "kitchen-sim1",
                            hysteresis: float = DEFAULT_HYSTERESIS):
    """``policy(task, waypoints, current_agent, free_agents, kitchen) -> segments`` for
    :func:`simulator.executor.run`: :func:`split_by_suitability` of the agents' Φ along the
    waypoints, handing over only where both agents reach the surface point under the
    waypoint. ``hysteresis`` ≥ 0 is the margin of Φ a taker must gain."""
    if hysteresis < 0:
        raise SuitabilityError(f"hysteresis must be >= 0, got {hysteresis}")
    mounts = {m.agent: m for m in kitchen_mounts(scenario)}
    speeds = {r["id"]: float(r.get("speed") or 0.0) for r in scenario_data()["robots"]}

    def policy(task: Any, waypoints: np.ndarray, current_agent: str,
               free_agents: Sequence[str], kitchen: Any) -> Segments:
        names = [current_agent] + [a for a in dict.fromkeys(free_agents) if a != current_agent]
        unknown = [a for a in names if a not in mounts]
        if unknown:
            raise SuitabilityError(f"agents: {unknown} are not in scenario {scenario!r}")
        name = task.get("object") if isinstance(task, dict) else getattr(task, "object", None)
        item = ITEMS.get(name) or _added_item(kitchen, name)
        full = np.asarray(waypoints, dtype=float)
        if len(names) == 1 or len(full) < 2:
            return [(current_agent, 0, len(full) - 1)]
        index = sorted(set(range(0, len(full), STRIDE)) | {len(full) - 1})
        points = full[index]
        # The item changes hands only where it is put down on the table, so over the table
        # Φ is evaluated where it would rest (below the waypoint); elsewhere at the waypoint.
        put_down = [_put_down(kitchen, name, p) for p in points]
        at = np.array([p if d is None else d for p, d in zip(points, put_down)])
        configs = {a: trajectory_configs(kitchen, a, at) for a in names}
        agents = [PlacedAgent(a, mounts[a].model, None, np.empty((0, 4)),
                              speeds[a] if mounts[a].mobile else 0.0) for a in names]
        # Each agent's motion starts where it is now (its arm and, for CAPDI, its base).
        starts = {a: (kitchen.arm_q(a), np.array([*kitchen.base_xyz[a], mounts[a].base_yaw]))
                  for a in names}
        values = phi_from_configs(agents, configs, item, starts)
        reach: dict[tuple[str, int], bool] = {}
        ends = (at[0], at[-1])
        # items standing, and places where running tasks will put theirs
        others = [o.xy for o in clearance.obstacles(kitchen, name)]

        def can_hand_over(i: int, giver: str, taker: str) -> bool:
            if put_down[i] is None or min(np.linalg.norm(put_down[i][:2] - e[:2])
                                          for e in ends) < MIN_CARRY:
                return False
            if any(np.linalg.norm(put_down[i][:2] - xy) < CLEAR_OF_ITEMS for xy in others):
                return False  # another item stands there
            for a in (giver, taker):
                if (a, i) not in reach:
                    # the item never rests exactly where it was aimed: both must reach
                    # PLACE_TOLERANCE around the point, not only the point
                    reach[a, i] = all(reaches(kitchen, a, put_down[i] + d)
                                      for d in _TOLERANCE_OFFSETS)
            return reach[giver, i] and reach[taker, i]

        # Φ and p1..p6 of the last split (for reports): per agent, at the evaluated points
        policy.last = {"index": index, "points": at, **values}
        segments = split_by_suitability(points, current_agent, names[1:],
                                        lambda a, _pts: values[a]["phi"], hysteresis,
                                        can_hand_over)
        return [(a, index[i0], index[i1]) for a, i0, i1 in segments]

    policy.last = {}
    return policy
