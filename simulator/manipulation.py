"""One agent's manipulation in simulated time: pick an item up where it rests, carry it,
put it down (paper section 5's tasks), plus the planned path a handover policy splits.

Every function here returns a generator advanced once per physics step (see
:mod:`simulator.motion`) or plans with IK only. Fixed arms carry along a Cartesian path out of
and into the pick/place approaches, with a joint-space crossing in between; if that would hit
another item (standing, or about to be put down by a running task), along the lowest clear
path the arm can follow (:mod:`simulator.clearance`). The arm and the item keep clear of the
furniture: the joint-space moves go around it, the ways in are on an IK branch that does
(:mod:`simulator.ways_in`, :mod:`simulator.carry_paths`), the lift out of the pick (off a
shelf: raised first) and a detour around the items are checked with the item, and the hand
leaves a place the way it came in. CAPDI, its hand tucked over its base, first drives along
its path to a base pose that reaches the item, then to one that reaches the place; a drive
that would take its base, arm or item into the furniture is not made (the task fails
naming the part).
"""
from __future__ import annotations

import functools
from collections.abc import Iterator

import numpy as np

from simulator import carry_paths, clearance, grip, ik, motion, ways_in
from simulator.motion import MotionError
from simulator.robot_models import AgentMount
from simulator.world import Kitchen


def destination(task: dict) -> str:
    """Named location where the task puts its object (unpack: onto the table's left part)."""
    return "table_left" if task["action"] == "unpack" else task["location"]


def _pick_point(kitchen: Kitchen, obj: str) -> np.ndarray:
    pos, _ = kitchen.object_pose(obj)
    return pos


def _mobile_base_for(kitchen: Kitchen, agent: str, xyz: np.ndarray, axis) -> np.ndarray:
    """The reachable base pose along the path nearest (in arc length) to the current one."""
    found = _mobile_reach(kitchen, agent, xyz, axis)
    if found is None:
        raise MotionError(f"{agent}: no base pose on its path reaches {np.round(xyz, 3).tolist()}")
    return found[1]


# Base poses CAPDI's reach search tries: its path sampled every 5 cm.
BASE_STEP = 0.05


@functools.cache
def _base_samples(mount: AgentMount) -> tuple[motion.PathPolyline, np.ndarray, np.ndarray]:
    """(path, samples (k, 3), their arc lengths (k,)): fixed per mount, so computed once
    (the search below runs hundreds of times per execution)."""
    path = motion.PathPolyline(mount.path)
    samples = mount.path_samples(BASE_STEP)
    return path, samples, np.array([path.locate(b) for b in samples])


def _mobile_reach(kitchen: Kitchen, agent: str, xyz: np.ndarray, axis,
                  seed: np.ndarray | None = None,
                  within: float = np.inf) -> tuple[np.ndarray, np.ndarray] | None:
    """(q, base) at the reaching base pose nearest (in arc length) to the current one, at
    most ``within`` metres of path away."""
    from simulator.reach import grasp_config

    mount = kitchen.mounts[agent]
    path, samples, arcs = _base_samples(mount)
    here = path.locate(kitchen.base_xyz[agent])
    away = [abs(s - here) for s in arcs.tolist()]
    order = sorted((i for i, d in enumerate(away) if d <= within), key=away.__getitem__)
    saved = kitchen.base_xyz[agent]
    if order:
        # Trying a pose (grasp_config) puts the arm back where it was, at rest (set_arm
        # zeroes the joint velocities). Done once here, so that skipping poses below leaves
        # the world exactly as trying them would.
        kitchen.set_arm(agent, kitchen.arm_q(agent))
    try:
        entry = motion.entry_point(np.asarray(xyz, float), axis)
        for i in order:
            b = tuple(float(c) for c in samples[i])
            # most poses are too far for the arm: IK's own fast rejection, without moving
            # the robot there first
            if ik.out_of_reach(mount.model, mount.base_pose(b), xyz, axis):
                continue
            kitchen.set_base(agent, b)
            # the hand must also get out along the approach from there
            q = grasp_config(kitchen, agent, xyz, axis, seed=seed)
            if q is not None and ik.solve(
                    mount.model, kitchen.base_transform(agent), entry, axis,
                    axis_tol=motion.TRANSIT_AXIS_TOL, axis_weight=0.05).ok:
                return q, samples[i].copy()
    finally:
        kitchen.set_base(agent, saved)
    return None


def pick_and_place(kitchen: Kitchen, agent: str, obj: str, place: np.ndarray,
                   speed: float, log: list) -> Iterator[None]:
    """One agent moves ``obj`` from where it rests to ``place`` (object centre)."""
    pick = _pick_point(kitchen, obj)
    pick_ax = motion.approach_at(kitchen, pick)
    place_ax = motion.approach_at(kitchen, place)
    mount = kitchen.mounts[agent]
    if mount.mobile:
        # it drives with its hand over its base (at rest, out ahead, it swept through the tap)
        yield from _tuck(kitchen, agent)
        base = _mobile_base_for(kitchen, agent, pick, pick_ax)
        yield from ways_in.drive_clear(kitchen, agent, base, speed)
    down = motion.line(motion.entry_point(pick, pick_ax), pick)
    # solved backwards from a verified grasp, then played forwards
    qs = ways_in.way_in(kitchen, agent, down, pick, pick_ax, kitchen.arm_q(agent))
    yield from ways_in.move_clear(kitchen, agent, qs[0])
    yield from motion.move_joints(kitchen, agent, qs, down)
    cid = grip.grasp(kitchen, agent, obj)
    log.append(("grasp", agent, obj))
    try:  # a carry that cannot be made drops the item where it is: the task fails visibly
        if mount.mobile:
            # lift a little (the arm is low: the full entry height may be out of its reach),
            # drive to a base pose that reaches the place, then go in from where the hand is
            up = ways_in.pick_leg(pick, pick_ax, 0.05)
            q_up = motion.ik_chain(kitchen, agent, up, np.tile(pick_ax, (len(up), 1)),
                                   kitchen.arm_q(agent), ways_in.near(up, pick))
            _check_leg(kitchen, agent, obj, [kitchen.arm_q(agent)] + q_up)
            yield from motion.move_joints(kitchen, agent, q_up, up)
            grip.hold_level(kitchen, obj)
            yield from _tuck(kitchen, agent, obj)
            base = _mobile_base_for(kitchen, agent, place, place_ax)
            yield from ways_in.drive_clear(kitchen, agent, base, speed, obj)
            here = kitchen.tool_pose(agent)[:3, 3]
            leg = ways_in.place_leg(place, place_ax)
            first = motion.line(here, leg[0])
            pts = np.concatenate([first, leg[1:]])
            split = (0, len(first) - 1)
            pick = here
        else:
            pts, split = _carry_split(kitchen, obj, pick, pick_ax, place, place_ax)
            if abs(pick_ax[2]) < 0.5:  # off a shelf: raised first (its crossing starts out)
                head = ways_in.pick_leg(pick, pick_ax)
                pts = np.concatenate([head, pts[split[0] + 1:]])
                split = (len(head) - 1, split[1] + len(head) - 1 - split[0])
            if abs(place_ax[2]) < 0.5:  # into a shelf (its crossing ends at the entry point)
                pts = np.concatenate([pts[:split[1]], ways_in.place_leg(place, place_ax)])
        qs, pts, k = _plan_carry(kitchen, agent, obj, pts, split, pick, pick_ax, place,
                                 place_ax)
        if not mount.mobile:
            qs, pts, k = _clear_of_items(kitchen, agent, obj, (qs, pts, k),
                                         pick, pick_ax, place, place_ax, log)
    except MotionError:
        grip.release(kitchen, cid)
        raise
    # out of the pick along its approach, then held upright (CAPDI's already is)
    lift = 0 if mount.mobile else min(k, len(ways_in.pick_leg(pick, pick_ax)))
    yield from motion.move_joints(kitchen, agent, qs[:lift], pts[:lift])
    if not mount.mobile:
        grip.hold_level(kitchen, obj)
    yield from motion.move_joints(kitchen, agent, qs[lift:k], pts[lift:k])
    yield from motion.move_joints(kitchen, agent, qs[k:], pts[k:])
    # The item trails a moving hand (a force-bounded grip on a kinematic arm): let it settle
    # before letting go. Put-down errors in the full runs: at most 11 mm, was 17 mm.
    yield from motion.wait(0.3)
    grip.release(kitchen, cid)
    log.append(("release", agent, obj))
    yield from motion.wait(0.3)
    if k < len(qs):  # out the way it came in (clear of the furniture: ways_in.way_in)
        yield from motion.move_joints(kitchen, agent, qs[k:][::-1], pts[k:][::-1])
    else:  # a carry around other items (_clear_of_items) is one chain: straight back up
        back = motion.line(place, motion.entry_point(place, place_ax))
        yield from motion.move_joints(kitchen, agent, motion.ik_chain(
            kitchen, agent, back, np.tile(place_ax, (len(back), 1)), kitchen.arm_q(agent),
            ways_in.near(back, place)), back)
    if mount.mobile:  # ready to drive on (at rest its hand may be in the tap)
        yield from _tuck(kitchen, agent)
    else:
        yield from ways_in.move_clear(kitchen, agent, kitchen.rest_pose(agent))


# CAPDI drives with what it holds close over its arm's base (a little behind it, away from
# the arm's reach direction), not out ahead: there the item hit the fridge's side wall
# while driving behind the table.
TUCK = np.array([0.0, -0.03, 0.45])


def _tuck(kitchen: Kitchen, agent: str, obj: str | None = None) -> Iterator[None]:
    """Bring the hand to TUCK over the arm base for driving (stays put if out of reach), on
    the IK branch nearest the arm's that keeps it clear of the furniture (after a place on
    the table's centre from behind it, the nearest one had the elbow in the freezer)."""
    T = kitchen.base_transform(agent)
    goal = T[:3, 3] + TUCK
    scene = carry_paths.Scene(kitchen, agent, obj)
    for res in ik.candidates(kitchen.mounts[agent].model, T, goal, (0.0, 0.0, -1.0),
                             seed=kitchen.arm_q(agent), axis_tol=motion.TRANSIT_AXIS_TOL,
                             axis_weight=0.05):
        if res.ok and scene.clearance(res.q)[0][0] >= -carry_paths.ENDPOINT_TOLERANCE:
            yield from ways_in.move_clear(kitchen, agent, res.q, obj)
            return


# A tall item hangs ~0.1 m below the hand: tilted by the transit tolerance (1.2 rad) its
# bottom swings sideways into its neighbours, so a clear path keeps the hand nearly upright.
CLEAR_TILT = 0.25    # rad
MAX_JOINT_STEP = 0.5  # rad between consecutive keyframes 2 cm apart: more is a branch jump


def _clear_of_items(kitchen: Kitchen, agent: str, obj: str, planned, pick, pick_ax, place,
                    place_ax, log: list):
    """The planned carry, or, if the item would hit another item on its way (one standing
    or about to be put down: :mod:`simulator.clearance`), the lowest clear path (straight or
    coming in from a side) that the arm can follow and that stays clear; the planned one
    if there is none (then ``("no_clear_path", agent, obj)`` goes to ``log``: the task's
    record says so). Only for top-down picks and places (table and box), where concurrent
    tasks put items in each other's way: one IK chain along the whole path, seeded
    forwards, so no joint-space swing between two branches. Up to 9 IK chains, only when
    the planned carry would hit."""
    down = np.array([0.0, 0.0, -1.0])
    if not (np.allclose(pick_ax, down) and np.allclose(place_ax, down)):
        return planned
    a, b = motion.entry_point(pick, pick_ax), motion.entry_point(place, place_ax)
    legs = clearance.legs_of(pick, a, b, place)
    if not clearance.collisions(kitchen, obj, planned[1], legs):
        return planned
    for way in clearance.detours(kitchen, obj, a, b, legs):
        pts = np.concatenate([motion.line(pick, a), way[1:], motion.line(b, place)[1:]])
        strict = ways_in.near(pts, pick) | ways_in.near(pts, place)
        try:
            qs = motion.ik_chain(kitchen, agent, pts, np.tile(down, (len(pts), 1)),
                                 kitchen.arm_q(agent), strict, tilt=CLEAR_TILT)
        except MotionError:
            continue
        steps = np.abs(np.diff(np.array([kitchen.arm_q(agent)] + qs), axis=0)).max(axis=1)
        # nor the furniture (the tap stands among the table's slots)
        if (steps.max() < MAX_JOINT_STEP and not clearance.collisions(kitchen, obj, pts, legs)
                and not carry_paths.blocked(kitchen, agent, qs, obj)):
            return qs, pts, len(qs)
    log.append(("no_clear_path", agent, obj))
    return planned


def _check_leg(kitchen: Kitchen, agent: str, obj: str, qs: list[np.ndarray],
               doing: str = "lifting the {} out") -> None:
    """MotionError naming the part if moving ``obj`` through keyframes ``qs`` (a Cartesian
    leg: out of the pick, into the place) takes the arm or the item into the furniture."""
    part = carry_paths.blocked(kitchen, agent, qs, obj)
    if part:
        raise MotionError(f"{agent}: {doing.format(obj)} would take its arm or the {obj} "
                          f"into the {part}")


def _plan_carry(kitchen: Kitchen, agent: str, obj: str, pts: np.ndarray,
                split: tuple[int, int], pick, pick_ax, place,
                place_ax) -> tuple[list[np.ndarray], np.ndarray, int]:
    """Joint keyframes for a carry along ``pts``: Cartesian (IK per waypoint) where the
    hand goes out of/into a place (exact approach axis), joint-space in between (the
    middle of the path, where reach is easiest in joint space). Returns (qs, tool points,
    index where the final approach starts)."""
    i_a2, i_b2 = split
    head, tail = pts[:i_a2 + 1], pts[i_b2:]
    q_head = [kitchen.arm_q(agent)] if i_a2 == 0 else motion.ik_chain(
        kitchen, agent, head, np.tile(pick_ax, (len(head), 1)), kitchen.arm_q(agent),
        ways_in.near(head, pick))
    _check_leg(kitchen, agent, obj, q_head)
    # into a shelf: raised less, down to level with the place, where the arm cannot reach
    # the raised way in
    rise = ways_in.SHELF_RISE
    rises = (rise,) if abs(place_ax[2]) > 0.5 else (rise, rise / 2, 0.0)
    for n, rise in enumerate(rises):
        if n:
            tail = ways_in.place_leg(place, place_ax, rise)
        try:
            q_tail = ways_in.way_in(kitchen, agent, tail, place, place_ax, q_head[-1])
            break
        except MotionError:
            if n == len(rises) - 1:
                raise
    # top-down: coming down to the entry point on the way in took the pasta into the tap;
    # the crossing, which goes around the furniture, goes on to the entry point instead.
    # (Into a shelf the item goes in raised; there its bounding cylinder, wider than a box,
    # is too coarse a check: it flagged the milk's way in, clear in the physics.)
    short = motion.line(motion.entry_point(place, place_ax), place)
    if abs(place_ax[2]) > 0.5 and carry_paths.blocked(kitchen, agent, q_tail, obj):
        if len(tail) > len(short):
            tail = short
            q_tail = ways_in.way_in(kitchen, agent, tail, place, place_ax, q_head[-1])
        _check_leg(kitchen, agent, obj, q_tail, "setting the {} down")
    # in joint space, clear of the furniture (a straight move swung items into cupboards)
    q_mid, p_mid = ways_in.dense(kitchen, agent, carry_paths.plan(kitchen, agent, q_head[-1],
                                                           q_tail[0], obj))
    qs = q_head + q_mid[1:-1] + q_tail
    return qs, np.concatenate([head, p_mid[1:-1], tail]), len(qs) - len(q_tail)


def planned_waypoints(kitchen: Kitchen, obj: str, place: np.ndarray) -> np.ndarray:
    """The object's planned path for a task (what a handover policy splits)."""
    pick = _pick_point(kitchen, obj)
    return _carry(kitchen, obj, pick, motion.approach_at(kitchen, pick), place,
                  motion.approach_at(kitchen, place))


def _carry(kitchen: Kitchen, obj: str, pick, pick_ax, place, place_ax) -> np.ndarray:
    clear = motion.clearance_z(kitchen, obj, motion.entry_point(pick, pick_ax),
                               motion.entry_point(place, place_ax))
    return motion.carry_waypoints(pick, pick_ax, place, place_ax, clear)


def _carry_split(kitchen: Kitchen, obj: str, pick, pick_ax, place,
                 place_ax) -> tuple[np.ndarray, tuple[int, int]]:
    """The carry waypoints and the indices where its free crossing starts and ends."""
    clear = motion.clearance_z(kitchen, obj, motion.entry_point(pick, pick_ax),
                               motion.entry_point(place, place_ax))
    pts = motion.carry_waypoints(pick, pick_ax, place, place_ax, clear)
    return pts, motion.split_carry(pts, pick, place, pick_ax, place_ax, clear)


# Where an item may be put down between two agents of a shared task: the table (paper
# section 5: M1 sets the pasta down on the table for M2; M0 for CAPDI).
HANDOVER_SURFACES = ("table",)


# m around a raised surface kept free by an item put down next to it: the box's walls
# (1 cm) stand outside its floor, and an item set down on one tips over into the box.
RIM = 0.015


def handover_point(kitchen: Kitchen, obj: str, xyz: np.ndarray) -> np.ndarray:
    """Where ``obj`` is put down between two agents below waypoint ``xyz`` (on the table);
    MotionError if no handover surface is under it or the item would stand against a
    surface raised above the table there (within RIM of it, e.g. the grocery box)."""
    at = surface_point_under(kitchen, obj, xyz, HANDOVER_SURFACES)
    spec = kitchen.specs[obj]
    bottom = at[2] - spec.height / 2
    for s in kitchen.surfaces.values():
        x0, x1, y0, y1 = s.rect
        gap = np.hypot(max(x0 - at[0], 0.0, at[0] - x1), max(y0 - at[1], 0.0, at[1] - y1))
        if bottom + 0.005 < s.z < bottom + spec.height and gap < spec.radius + RIM:
            raise MotionError(f"handover point {np.round(at, 3).tolist()} is against "
                              f"the {s.name}")
    return at


def surface_point_under(kitchen: Kitchen, obj: str, xyz: np.ndarray,
                        among: tuple[str, ...] | None = None) -> np.ndarray:
    """Where ``obj`` rests if put down below ``xyz`` (on the highest surface there, of the
    surfaces named in ``among`` if given)."""
    best = None
    for s in kitchen.surfaces.values():
        if among is not None and s.name not in among:
            continue
        x0, x1, y0, y1 = s.rect
        if x0 <= xyz[0] <= x1 and y0 <= xyz[1] <= y1 and s.z <= xyz[2] + 1e-6:
            if best is None or s.z > best.z:
                best = s
    if best is None:
        raise MotionError(f"no surface under handover point {np.round(xyz, 3).tolist()}")
    return np.array([xyz[0], xyz[1], best.z + kitchen.specs[obj].height / 2 + 0.002])


def reach_config(kitchen: Kitchen, agent: str, xyz: np.ndarray,
                 seed: np.ndarray | None = None,
                 within: float = np.inf) -> tuple[np.ndarray, np.ndarray] | None:
    """The reach test of handovers (the executor's and the suitability policy's): an
    FK-verified IK configuration putting ``agent``'s hand at ``xyz`` with the grasp axis
    there (:func:`simulator.motion.approach_at`), as ``(q, arm base position)``, or None.
    A fixed arm from its base; CAPDI from the base pose on its path nearest to where it is,
    collision-free and able to leave along the approach. ``seed`` is tried first (keeps
    consecutive waypoints on one IK branch); ``within`` bounds how far (m of path) CAPDI may
    drive for it. Cost: one IK (fixed), up to one per path sample (CAPDI)."""
    axis = motion.approach_at(kitchen, xyz)
    mount = kitchen.mounts[agent]
    if mount.mobile:
        return _mobile_reach(kitchen, agent, xyz, axis, seed, within)
    res = ik.solve(mount.model, kitchen.base_transform(agent), xyz, axis, seed=seed)
    return (res.q, np.asarray(kitchen.base_xyz[agent], float)) if res.ok else None


def reaches(kitchen: Kitchen, agent: str, xyz: np.ndarray) -> bool:
    """Whether :func:`reach_config` finds a configuration."""
    return reach_config(kitchen, agent, xyz) is not None


def unreachable_segment(kitchen: Kitchen, obj: str, segments, wps: np.ndarray,
                         place: np.ndarray) -> str:
    """Why a split cannot be executed ('' if it can): every agent must reach
    where it picks the item up and where it puts it down."""
    pick = _pick_point(kitchen, obj)
    for k, (who, i0, i1) in enumerate(segments):
        try:
            start = pick if k == 0 else handover_point(kitchen, obj, wps[i0])
            end = place if k == len(segments) - 1 else handover_point(kitchen, obj, wps[i1])
        except MotionError as exc:
            return str(exc)
        for name, xyz in (("start", start), ("end", end)):
            if not reaches(kitchen, who, xyz):
                return (f"segment {k} ({who}) cannot reach its {name} "
                        f"{np.round(xyz, 3).tolist()}")
    return ""
