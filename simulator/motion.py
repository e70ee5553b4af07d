"""Motions in simulated time: arm moves, grasp/release, CAPDI's drive, the fridge door.

Each motion is a generator that advances by one physics step per ``next()`` (cooperative
multitasking): the executor advances every active task's generator once, then steps the
world, so several robots move at the same time. Arm moves interpolate joints linearly
between IK keyframes, timed by the joint speed limits and the end-effector speed limit, and
drive the arm kinematically along that trajectory (:meth:`Kitchen.drive_arm`): the arms
follow their speed-limited trajectories exactly while the items (held by a force-bounded
grasp constraint), the fridge door (a motor) and all contacts are simulated.

Grasp placement data (where each item goes on each surface) lives here too.
"""
from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np

from simulator import clearance, ik
from simulator.reach import DOWN, INTO_WALL
from simulator.world import DOOR_OPEN, DT, OBJECTS, Kitchen

Step = Iterator[None]

# Where each item is put at each named location (x, y); z comes from the surface. The pasta
# stands at x = 0.16 on table_center (was 0.19, at M1's reach limit): from there M1 can carry
# it a few cm to the right on the table, where M2 reaches it (kitchen-sim1 task 9, section 5).
SLOTS: dict[str, dict[str, tuple[float, float]]] = {
    "table_left": {"juice": (-0.607, -0.06), "milk": (-0.494, -0.06), "pasta": (-0.40, -0.05),
                   "tomato": (-0.33, 0.12), "coffee": (-0.40, 0.20), "sugar": (-0.72, -0.06)},
    "table_center": {"tomato": (0.14, 0.17), "pasta": (0.16, 0.06), "milk": (0.16, 0.10),
                     "juice": (0.16, 0.10), "coffee": (0.16, 0.10), "sugar": (0.16, 0.10)},
    "left_cupboard_lower": {o: (-1.15, 0.6) for o in OBJECTS},
    "left_cupboard_middle": {o: (-1.15, 0.6) for o in OBJECTS},
    "right_cupboard_middle": {"tomato": (0.70, 0.56), "pasta": (0.60, 0.56),
                              **{o: (0.65, 0.56) for o in ("milk", "juice", "coffee", "sugar")}},
    "fridge_shelf": {"milk": (-0.07, 0.82), "juice": (0.10, 0.80),
                     **{o: (0.05, 0.82) for o in ("tomato", "pasta", "coffee", "sugar")}},
}
# The support surface under each named location (contact-checked outcome).
SURFACE_OF_LOCATION = {
    "table_left": "table", "table_center": "table", "fridge_shelf": "fridge",
    "left_cupboard_lower": "left_cupboard_lower", "left_cupboard_middle": "left_cupboard_middle",
    "right_cupboard_middle": "right_cupboard_middle",
}
SHELVES = {"left_cupboard_lower", "left_cupboard_middle", "right_cupboard_middle", "fridge"}
LIFT = 0.12          # m above a top-down pick/place (clears the box's walls)
SHELF_DEPTH = 0.20   # m in front of a shelf slot where the hand enters/leaves
WAYPOINT_STEP = 0.02
# m a surface's top may lie above a place's recorded position and still be under it (a place
# recorded at the surface's own height, within rounding)
ON_TOP = 0.01


class MotionError(RuntimeError):
    """A motion cannot be planned (no IK solution along it)."""


def surface_at(kitchen: Kitchen, location: str, position: Sequence[float] | None = None) -> str:
    """The kitchen's surface at the named ``location``: the one its slots are on; for a place
    the kitchen has no slots for (one a user added), the highest surface under ``position``
    (the place's x, y, z, as the problem gives it): x, y inside its rectangle and its top at
    most ON_TOP above z. MotionError naming the location when there is none."""
    if location in SURFACE_OF_LOCATION:
        return SURFACE_OF_LOCATION[location]
    if position is None:
        raise MotionError(f"location {location!r}: the kitchen has no such place and the "
                          "problem gives no position for it")
    x, y, z = (float(c) for c in position)
    under = [s for s in kitchen.surfaces.values()
             if s.rect[0] <= x <= s.rect[1] and s.rect[2] <= y <= s.rect[3] and s.z <= z + ON_TOP]
    if not under:
        raise MotionError(f"location {location!r}: no surface of the kitchen under its "
                          f"position {[round(c, 3) for c in (x, y, z)]}")
    return max(under, key=lambda s: s.z).name


def slot_xyz(kitchen: Kitchen, obj: str, location: str,
             position: Sequence[float] | None = None) -> np.ndarray:
    """Centre of ``obj`` placed at ``location`` (resting on the surface there): its slot
    there; at a place the kitchen has no slots for, or for an item without a slot there (a
    user's object), ``position``'s x, y (the place's, as the problem gives it) on the
    surface under the place (:func:`surface_at`)."""
    surf = kitchen.surfaces[surface_at(kitchen, location, position)]
    if obj in SLOTS.get(location, {}):
        x, y = SLOTS[location][obj]
    elif position is not None:
        x, y = float(position[0]), float(position[1])
    else:
        raise MotionError(f"no slot for {obj!r} at location {location!r}, and the problem "
                          "gives no position for it")
    # let go 1.5 cm above a shelf (its front edge must not catch the item), 2 mm above the table
    lift = 0.015 if surf.name in SHELVES else 0.002
    return np.array([x, y, surf.z + kitchen.specs[obj].height / 2 + lift])


def approach_at(kitchen: Kitchen, xyz: np.ndarray) -> tuple[float, float, float]:
    """Top-down unless the point is on a shelf (then into the wall)."""
    for name in SHELVES:
        s = kitchen.surfaces[name]
        x0, x1, y0, y1 = s.rect
        if x0 <= xyz[0] <= x1 and y0 <= xyz[1] <= y1 and 0.0 < xyz[2] - s.z < 0.3:
            return INTO_WALL
    return DOWN


def entry_point(xyz: np.ndarray, approach) -> np.ndarray:
    """Where the hand waits before going in along ``approach`` (and leaves to after)."""
    a = np.asarray(approach, float)
    return xyz - a * (LIFT if a[2] < 0 else SHELF_DEPTH)


def line(a: np.ndarray, b: np.ndarray, step: float = WAYPOINT_STEP) -> np.ndarray:
    n = max(1, int(math.ceil(np.linalg.norm(b - a) / step)))
    return a + (b - a) * (np.arange(n + 1)[:, None] / n)


def carry_waypoints(pick: np.ndarray, pick_axis, place: np.ndarray, place_axis,
                    clear_z: float = 0.0) -> np.ndarray:
    """The object's path from ``pick`` to ``place``: out along the pick approach, up to
    ``clear_z`` if lower (the centre height that clears obstacles on the way), across, down,
    in along the place approach; (N, 3), every ~2 cm."""
    a, b = entry_point(pick, pick_axis), entry_point(place, place_axis)
    # rise while already moving away (points right above a pick near the base are the
    # hardest to reach), cross, and come down before the place entry
    a2, b2 = _crossing(a, b, pick_axis, place_axis, clear_z)
    return np.concatenate([line(pick, a), line(a, a2)[1:], line(a2, b2)[1:], line(b2, b)[1:],
                           line(b, place)[1:]])


def _crossing(a: np.ndarray, b: np.ndarray, pick_axis, place_axis,
              clear_z: float) -> tuple[np.ndarray, np.ndarray]:
    """Start and end of the free crossing. From/to a shelf the crossing starts/ends right
    at the shelf's entry; above a table or the box it rises/descends while moving."""
    a2 = a.copy() if abs(pick_axis[2]) < 0.5 else np.array(
        [*(a[:2] + 0.3 * (b[:2] - a[:2])), max(a[2], clear_z)])
    b2 = b.copy() if abs(place_axis[2]) < 0.5 else np.array(
        [*(a[:2] + 0.7 * (b[:2] - a[:2])), max(b[2], clear_z)])
    return a2, b2


def split_carry(pts: np.ndarray, pick: np.ndarray, place: np.ndarray,
                pick_axis, place_axis, clear_z: float = 0.0) -> tuple[int, int]:
    """Indices of the crossing's start (a2) and end (b2) in ``carry_waypoints``' output."""
    a, b = entry_point(pick, pick_axis), entry_point(place, place_axis)
    n1 = len(line(pick, a)) - 1
    a2, b2 = _crossing(a, b, pick_axis, place_axis, clear_z)
    i_a2 = n1 + len(line(a, a2)) - 1
    i_b2 = i_a2 + len(line(a2, b2)) - 1
    return i_a2, i_b2


def clearance_z(kitchen: Kitchen, obj: str, a: np.ndarray, b: np.ndarray,
                margin: float = 0.12) -> float:
    """Centre height at which ``obj`` passes over every other item standing within
    ``margin`` of the segment a-b (xy), with 2 cm to spare; 0 if none is in the way."""
    top = 0.0
    a2, b2 = a[:2], b[:2]
    ab = b2 - a2
    for o in clearance.obstacles(kitchen, obj, reserved=False):
        t = float(np.clip(np.dot(o.xy - a2, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0))
        if np.linalg.norm(a2 + ab * t - o.xy) < margin:
            top = max(top, o.top)
    return top + 0.02 + kitchen.specs[obj].height / 2 if top > 0 else 0.0


TRANSIT_AXIS_TOL = 1.2   # rad: how far the hand may tilt between pick and place


def ik_chain(kitchen: Kitchen, agent: str, points: np.ndarray, axes: np.ndarray,
             q0: np.ndarray, strict: np.ndarray | None = None,
             tilt: float = TRANSIT_AXIS_TOL) -> list[np.ndarray]:
    """IK for every point, each seeded by the previous solution (one continuous branch).

    Points flagged in ``strict`` (default: all) need the exact approach axis; the others
    (transit) accept up to ``tilt`` rad of it.
    """
    model = kitchen.mounts[agent].model
    T = kitchen.base_transform(agent)
    strict = np.ones(len(points), bool) if strict is None else strict
    out, q = [], q0
    for pt, ax, st in zip(points, axes, strict):
        kw = {} if st else {"axis_tol": tilt, "axis_weight": 0.05}
        res = ik.solve(model, T, pt, ax, seed=q, iters=60, **kw)
        if not res.ok:  # near the workspace's edge: iterate longer
            res = ik.solve(model, T, pt, ax, seed=q, iters=300, **kw)
        if not res.ok:
            raise MotionError(f"{agent}: no IK solution at {np.round(pt, 3).tolist()}")
        q = res.q
        out.append(q)
    return out


def transit(kitchen: Kitchen, agent: str, q_a: np.ndarray, q_b: np.ndarray,
            step: float = WAYPOINT_STEP) -> tuple[list[np.ndarray], np.ndarray]:
    """Joint-space interpolation q_a -> q_b (no IK on the way), with the tool points it
    passes through (FK): ~``step`` metres apart."""
    model = kitchen.mounts[agent].model
    T = kitchen.base_transform(agent)
    pa = (T @ np.append(model.fk(q_a)[:3, 3], 1))[:3]
    pb = (T @ np.append(model.fk(q_b)[:3, 3], 1))[:3]
    n = max(2, int(math.ceil(np.linalg.norm(pb - pa) / step)) + 1)
    qs = q_a + (q_b - q_a) * np.linspace(0.0, 1.0, n)[:, None]
    pts = (T[:3, :3] @ model.fk(qs)[:, :3, 3].T).T + T[:3, 3]
    return list(qs), pts


def first_grasp(kitchen: Kitchen, agent: str, xyz: np.ndarray, axis,
                seed: np.ndarray | None = None) -> np.ndarray:
    """A verified IK solution for grasping/placing at ``xyz`` (furniture is avoided by
    the reach layout; other robots are dynamic obstacles the physics resolves)."""
    model = kitchen.mounts[agent].model
    res = ik.solve(model, kitchen.base_transform(agent), xyz, axis,
                   seed=kitchen.arm_q(agent) if seed is None else seed)
    if not res.ok:
        raise MotionError(f"{agent}: cannot reach {np.round(xyz, 3).tolist()}")
    return res.q


# -- per-step motions --------------------------------------------------------------------
def move_joints(kitchen: Kitchen, agent: str, qs: list[np.ndarray],
                pts: np.ndarray | None = None) -> Step:
    """Follow joint keyframes; each leg timed by the joint and end-effector speed limits."""
    model = kitchen.mounts[agent].model
    q_prev = kitchen.arm_q(agent)
    p_prev = None
    for i, q in enumerate(qs):
        dq = np.abs(q - q_prev)
        t = float(np.max(dq / model.max_joint_velocity))
        if pts is not None and p_prev is not None:
            t = max(t, float(np.linalg.norm(pts[i] - p_prev)) / model.max_speed)
        n = max(1, int(math.ceil(t / DT)))
        qd = (q - q_prev) / (n * DT)
        for k in range(1, n + 1):
            kitchen.drive_arm(agent, q_prev + (q - q_prev) * (k / n), qd)
            yield
        q_prev = q
        p_prev = pts[i] if pts is not None else None
    if qs:
        kitchen.drive_arm(agent, qs[-1])


def wait(seconds: float) -> Step:
    for _ in range(max(1, int(round(seconds / DT)))):
        yield


def drive(kitchen: Kitchen, agent: str, s_to: float, speed: float) -> Step:
    """Drive a mobile base along its path to arc length ``s_to`` at ``speed`` m/s."""
    path = PathPolyline(kitchen.mounts[agent].path)
    s = path.locate(kitchen.base_xyz[agent])
    n = max(1, int(math.ceil(abs(s_to - s) / speed / DT)))
    for k in range(1, n + 1):
        kitchen.set_base(agent, tuple(path.point(s + (s_to - s) * k / n)))
        yield


def door(kitchen: Kitchen, open_: bool) -> Step:
    target = DOOR_OPEN if open_ else 0.0
    kitchen.set_door_target(target)
    for _ in range(int(6.0 / DT)):
        if abs(kitchen.door_angle() - target) < 0.02:
            return
        yield


class PathPolyline:
    """Arc-length parametrization of a drivable path."""

    def __init__(self, points) -> None:
        self.pts = np.asarray(points, float)
        seg = np.linalg.norm(np.diff(self.pts, axis=0), axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def length(self) -> float:
        return float(self.cum[-1])

    def point(self, s: float) -> np.ndarray:
        s = min(max(s, 0.0), self.length)
        i = int(np.clip(np.searchsorted(self.cum, s) - 1, 0, len(self.pts) - 2))
        seg = self.cum[i + 1] - self.cum[i]
        t = 0.0 if seg == 0 else (s - self.cum[i]) / seg
        return self.pts[i] + (self.pts[i + 1] - self.pts[i]) * t

    def locate(self, xyz) -> float:
        """Arc length of the path point closest to ``xyz``."""
        best, best_d = 0.0, math.inf
        x = np.asarray(xyz, float)
        for i in range(len(self.pts) - 1):
            a, b = self.pts[i], self.pts[i + 1]
            ab = b - a
            t = float(np.clip(np.dot(x - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0))
            d = float(np.linalg.norm(a + ab * t - x))
            if d < best_d:
                best, best_d = self.cum[i] + t * np.linalg.norm(ab), d
        return best
