"""The Cartesian ways into a grasp or a place and the joint-space moves between them, kept
clear of the furniture (:mod:`simulator.carry_paths`) for :mod:`simulator.manipulation`, and
CAPDI's drives, checked against it: a way in is solved backwards from a verified
configuration at its end, on another IK branch where the nearest one takes the arm into the
furniture; a shelf is entered raised and the item set down at its slot (it hangs in its
grasp and caught shelves' front edges), and left raised first.
"""
from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from simulator import carry_paths, ik, motion
from simulator.carry_paths import plan, tool_points
from simulator.motion import MotionError
from simulator.world import Kitchen


DRIVE_CHECK_STEP = 0.02  # m of path between the base poses a drive is checked at


def move_clear(kitchen: Kitchen, agent: str, q: np.ndarray,
               obj: str | None = None) -> Iterator[None]:
    """From where the arm is to ``q`` in joint space, clear of the furniture (holding
    ``obj``, if given): :func:`simulator.carry_paths.plan`."""
    qs = plan(kitchen, agent, kitchen.arm_q(agent), q, obj)[1:]
    if len(qs) == 1:  # straight: timed by the joints alone, as ever
        yield from motion.move_joints(kitchen, agent, qs)
    else:
        yield from motion.move_joints(kitchen, agent,
                                      *dense(kitchen, agent, [kitchen.arm_q(agent)] + qs))


def drive_clear(kitchen: Kitchen, agent: str, base: np.ndarray, speed: float,
                obj: str | None = None) -> Iterator[None]:
    """Drive to ``base`` (tucked, holding ``obj`` if given) after checking that the base,
    the arm and the item keep clear of the furniture all the way; MotionError naming the
    part if not (the path is the only one there is)."""
    path = motion.PathPolyline(kitchen.mounts[agent].path)
    s0, s1 = path.locate(kitchen.base_xyz[agent]), path.locate(base)
    n = max(1, int(np.ceil(abs(s1 - s0) / DRIVE_CHECK_STEP)))
    part = carry_paths.drive_blocked(
        kitchen, agent, np.array([path.point(s) for s in np.linspace(s0, s1, n + 1)]), obj)
    if part:
        what = f"{agent} holding the {obj}" if obj else agent
        raise MotionError(f"{what}: driving to {np.round(base, 3).tolist()} would go into "
                          f"the {part}")
    yield from motion.drive(kitchen, agent, s1, speed)


def dense(kitchen: Kitchen, agent: str, qs: list[np.ndarray]) -> tuple[list, np.ndarray]:
    """Keyframes ~2 cm of tool motion apart along joint-space legs through ``qs`` (as
    :func:`simulator.motion.transit` makes them: timed by the hand's speed too), with their
    tool points; the first keyframe is ``qs[0]``."""
    out, pts = [qs[0]], [tool_points(kitchen, agent, qs[:1])[0]]
    for qa, qb in zip(qs, qs[1:]):
        q_leg, p_leg = motion.transit(kitchen, agent, qa, qb)
        out += q_leg[1:]
        pts += list(p_leg[1:])
    return out, np.array(pts)


# m higher than it is let go at that an item goes onto a shelf, set down at its slot: it
# hangs 1.3-3 cm in its grasp (the heavier, the lower), and from 1.5 cm above the shelf
# (slot_xyz) it caught the shelf's front edge by up to 2 cm.
SHELF_RISE = 0.035


def place_leg(place: np.ndarray, place_ax, rise: float = SHELF_RISE) -> np.ndarray:
    """The hand's way in from the place's entry point: top-down straight in; into a shelf
    horizontally ``rise`` above the place, then down onto it."""
    b = motion.entry_point(place, place_ax)
    if abs(place_ax[2]) > 0.5:
        return motion.line(b, place)
    up = np.array([0.0, 0.0, rise])
    return np.concatenate([motion.line(b + up, place + up), motion.line(place + up, place)[1:]])


def pick_leg(pick: np.ndarray, pick_ax, out: float | None = None,
             rise: float = SHELF_RISE) -> np.ndarray:
    """The hand's way out of a grasp, ``out`` m back along its approach (default: to its
    entry point): top-down straight up; off a shelf ``rise`` up first, then out (slid out
    at its height, the item dragged along the shelf and, hanging in its grasp, ended the
    way out in the shelf's front edge: the carry on from there could not start)."""
    a = np.asarray(pick_ax, float)
    far = motion.entry_point(pick, a) if out is None else pick - a * out
    if abs(a[2]) > 0.5:
        return motion.line(pick, far)
    up = np.array([0.0, 0.0, rise])
    return np.concatenate([motion.line(pick, pick + up), motion.line(pick + up, far + up)[1:]])


def way_in(kitchen: Kitchen, agent: str, tail: np.ndarray, place, place_ax,
           seed: np.ndarray) -> list[np.ndarray]:
    """Joint keyframes along ``tail``, a Cartesian way in to ``place`` (a grasp or a
    place), solved backwards from a verified configuration there: the one nearest ``seed``
    (as ever), or, if the arm would go into the furniture along it, the first other IK
    solution whose way in keeps clear (M0's elbow went into the grocery box's wall going
    into the lower shelf); MotionError naming the part if none does."""
    model, T = kitchen.mounts[agent].model, kitchen.base_transform(agent)
    first = motion.first_grasp(kitchen, agent, place, place_ax, seed=seed)
    tried, blocked = [], ""
    others = (r.q for r in ik.candidates(model, T, place, place_ax) if r.ok)  # if needed
    for q_place in itertools.chain([first], others):
        if any(np.abs(q_place - q).max() < 0.05 for q in tried):
            continue
        tried.append(q_place)
        try:
            qs = motion.ik_chain(kitchen, agent, tail[::-1], np.tile(place_ax, (len(tail), 1)),
                                 q_place, near(tail[::-1], place))[::-1]
        except MotionError:
            continue
        part = carry_paths.blocked(kitchen, agent, qs)
        if not part:
            return qs
        blocked = blocked or part
    where = np.round(place, 3).tolist()
    if blocked:
        raise MotionError(f"{agent}: every way into {where} takes its arm into the {blocked}")
    raise MotionError(f"{agent}: no IK solution along the way into {where}")


def near(pts: np.ndarray, xyz: np.ndarray, radius: float = 0.03) -> np.ndarray:
    """Waypoints close to a grasp/place point: there the approach axis must be exact."""
    return np.linalg.norm(pts - xyz, axis=1) < radius
