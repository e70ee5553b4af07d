"""Joint-space moves that keep an arm, and the item it holds, clear of the furniture.

The carries of :mod:`simulator.manipulation` cross between their Cartesian legs (out of the
pick, into the place) in joint space, and an arm goes back to its home pose the same way;
a straight line in joint space can swing the hand through a cupboard's side wall, a shelf
or the fridge's wall (measured by :mod:`simulator.penetration`: in the paper runs up to
10 cm). Here such a move is checked against the furniture and, if it comes too close,
replaced by a path around it: RRT-connect in joint space (seeded, so runs stay
deterministic), shortened afterwards. No path: MotionError naming the part of the furniture
in the way; the task fails saying so. The Cartesian legs (ways in, lifts, detours around
items) and CAPDI's drives, which must go where they go, are only checked (:func:`blocked`,
:func:`drive_blocked`).

The check is geometry only (no pybullet query, nothing in the world moves): the furniture
is axis-aligned boxes (the fridge's door as it stands when planning); each arm link is the
cylinder of its URDF (:func:`simulator.urdf.arm_urdf`), taken as spheres along it; a held
item is a vertical cylinder (it is held level) of its bounding radius, centred at the tool
point, SAG lower (a held item hangs in its force-bounded grasp). The base column (link 1)
stands on its mount and is not checked, and arms ignore the fridge's door, as in the
physics (:class:`simulator.world.Kitchen`).

Cost: a move is checked at JOINT_STEP; a search, only when the straight move hits, takes
up to MAX_NODES extensions of a few checks each (a few hundred ms at worst).
"""
from __future__ import annotations

import math

import numpy as np
import pybullet as p

from simulator.motion import MotionError
from simulator.world import Kitchen

LINK_RADIUS = 0.035  # m: the arm links' cylinders (simulator.urdf.arm_urdf's radius)
MARGIN = 0.01        # m kept from the furniture where the endpoints allow it
JOINT_STEP = 0.03    # rad between checked configurations (~2 cm at the tool)
SAG = 0.013          # m a held item hangs below the tool point
LINK_SAMPLES = 12    # spheres per link (2.4 cm apart at most: at most 2 mm lost between)
EXTEND = 0.35        # rad: the RRT's step
# m an endpoint may already be inside (a hand grazing the table's edge as it grasps: the
# physics' own contact slop; simulator.penetration counts deeper ones)
ENDPOINT_TOLERANCE = 0.003
MAX_NODES = 1500
SHORTCUTS = 60
CHUNK = 16           # configurations checked at once


class Scene:
    """The furniture as one agent (holding ``obj``, or nothing) sees it while planning."""

    def __init__(self, kitchen: Kitchen, agent: str, obj: str | None = None,
                 bases: np.ndarray | None = None) -> None:
        self.agent, self.obj = agent, obj
        mount = kitchen.mounts[agent]
        self.model = mount.model
        self.T = kitchen.base_transform(agent)
        self.lower = np.asarray(self.model.joint_lower, float)
        self.upper = np.asarray(self.model.joint_upper, float)
        lo, hi, names, door = [], [], [], []
        for body in kitchen.furniture:
            if body == kitchen.door:
                a, b = p.getAABB(body, 0, physicsClientId=kitchen.cid)
            else:
                shape = p.getCollisionShapeData(body, -1, physicsClientId=kitchen.cid)[0]
                half = np.asarray(shape[3], float) / 2
                pos = np.asarray(p.getBasePositionAndOrientation(
                    body, physicsClientId=kitchen.cid)[0], float)
                a, b = pos - half, pos + half
            lo.append(a)
            hi.append(b)
            names.append(kitchen.part_names.get(body, f"furniture body {body}"))
            door.append(body == kitchen.door)
        spec = kitchen.specs[obj] if obj is not None else None
        self.item = None if spec is None else (spec.radius, spec.height / 2)
        # only what the arm (and what it holds) can get to from its base (from any of
        # ``bases``, for a drive): fewer boxes, faster checks
        lo, hi = np.array(lo, float), np.array(hi, float)
        at = np.atleast_2d(self.T[:3, 3] if bases is None else np.asarray(bases, float))
        gap = np.maximum(np.maximum(lo[None] - at[:, None], at[:, None] - hi[None]), 0.0)
        spread = self.model.reach + LINK_RADIUS + MARGIN + (
            0.0 if spec is None else spec.radius + spec.height / 2 + SAG)
        keep = np.linalg.norm(gap, axis=2).min(axis=0) <= spread
        self.lo, self.hi = lo[keep], hi[keep]
        self.names = [n for n, k in zip(names, keep) if k]
        self.arm_ignores = np.array(door)[keep]

    def clearance(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per configuration (N, dof): the smallest distance (m; negative: inside) from the
        arm and the held item to the furniture, and the index of the part it is to."""
        d = self.distances(qs)
        return d.min(axis=1), d.argmin(axis=1)

    def distances(self, qs: np.ndarray, T: np.ndarray | None = None) -> np.ndarray:
        """(N, parts): per configuration, the distance (m; negative: inside) from the arm
        and the held item to each part; with the base at ``T`` (N, 4, 4: a drive) if
        given, else where it is."""
        arm, item = self.apart(qs, T)
        return arm if item is None else np.minimum(arm, item)

    def apart(self, qs: np.ndarray,
              T: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """:meth:`distances` of the arm and of the held item (None: nothing held)."""
        qs = np.atleast_2d(qs)
        F = self.model.frames(qs)                               # (N, n+1, 4, 4) base frame
        T = np.broadcast_to(self.T, (len(qs), 4, 4)) if T is None else T
        origins = np.einsum("nij,nkj->nki", T[:, :3, :3], F[:, :, :3, 3]) + T[:, None, :3, 3]
        t = np.linspace(0.0, 1.0, LINK_SAMPLES)[None, None, :, None]
        a, b = origins[:, 1:-1, None, :], origins[:, 2:, None, :]
        pts = (a + (b - a) * t).reshape(len(qs), -1, 3)          # links 2..n
        gap = np.maximum(np.maximum(self.lo - pts[:, :, None, :],
                                    pts[:, :, None, :] - self.hi), 0.0)
        d = np.linalg.norm(gap, axis=-1) - LINK_RADIUS           # (N, P, B)
        d[:, :, self.arm_ignores] = np.inf
        d = d.min(axis=1)                                        # (N, B)
        if self.item is None:
            return d, None
        r, h = self.item
        c = origins[:, -1, :] - np.array([0.0, 0.0, SAG])
        gxy = np.maximum(np.maximum(self.lo[:, :2] - c[:, None, :2],
                                    c[:, None, :2] - self.hi[:, :2]), 0.0)
        dxy = np.linalg.norm(gxy, axis=-1) - r
        dz = np.maximum(self.lo[:, 2] - (c[:, None, 2] + h),
                        (c[:, None, 2] - h) - self.hi[:, 2])
        both = (dxy > 0) & (dz > 0)
        di = np.where(both, np.hypot(np.maximum(dxy, 0), np.maximum(dz, 0)),
                      np.maximum(dxy, dz))
        return d, di

    def dense(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
        """Configurations from qa to qb (both included), JOINT_STEP apart at most."""
        n = max(1, int(math.ceil(float(np.abs(qb - qa).max()) / JOINT_STEP)))
        return qa + (qb - qa) * np.linspace(0.0, 1.0, n + 1)[:, None]

    def free(self, qa: np.ndarray, qb: np.ndarray, floor: float) -> bool:
        """Whether the straight move qa -> qb keeps ``floor`` from the furniture (checked
        in chunks from qa on: a blocked move is usually found in the first)."""
        qs = self.dense(qa, qb)
        return all(self.clearance(qs[i:i + CHUNK])[0].min() >= floor
                   for i in range(0, len(qs), CHUNK))


def plan(kitchen: Kitchen, agent: str, qa: np.ndarray, qb: np.ndarray,
         obj: str | None = None) -> list[np.ndarray]:
    """Joint keyframes from ``qa`` to ``qb`` (both included) keeping ``agent``'s arm and the
    item it holds (``obj``) clear of the furniture: MARGIN, or as much as the endpoints
    have (an endpoint closer than that, e.g. an item just above its shelf, is allowed its
    distance everywhere, not less); the straight move when it is clear. MotionError naming
    the part when an endpoint is inside the furniture or no path is found."""
    scene = Scene(kitchen, agent, obj)
    qa, qb = np.asarray(qa, float), np.asarray(qb, float)
    ends, at = scene.clearance(np.array([qa, qb]))
    floor = min(MARGIN, float(ends.min())) - 1e-3
    what = f"{agent} holding {obj}" if obj else agent
    if ends.min() < -ENDPOINT_TOLERANCE:
        i = int(ends.argmin())
        raise MotionError(f"{what}: the move {'starts' if i == 0 else 'ends'} "
                          f"{-ends[i] * 100:.1f} cm inside the {scene.names[at[i]]}")
    if scene.free(qa, qb, floor):
        return [qa, qb]
    path = _rrt_connect(scene, qa, qb, floor)
    if path is None:
        d, part = scene.clearance(scene.dense(qa, qb))
        raise MotionError(f"{what}: no move clear of the furniture from "
                          f"{_tool(scene, qa)} to {_tool(scene, qb)}: the "
                          f"{scene.names[part[d.argmin()]]} is in the way")
    return _shorten(scene, path, floor)


def _tool(scene: Scene, q: np.ndarray) -> list[float]:
    F = scene.T @ scene.model.fk(q)
    return np.round(F[:3, 3], 3).tolist()


def _rrt_connect(scene: Scene, qa: np.ndarray, qb: np.ndarray,
                 floor: float) -> list[np.ndarray] | None:
    """RRT-connect (Kuffner and LaValle, 2000) between qa and qb within the joint limits;
    the random generator is seeded, so the same world plans the same path."""
    rng = np.random.default_rng(0)
    trees = ([qa], [-1]), ([qb], [-1])   # nodes, parents
    for k in range(MAX_NODES):
        grow, other = trees[k % 2], trees[1 - k % 2]
        target = rng.uniform(scene.lower, scene.upper)
        new = _extend(scene, grow, target, floor)
        if new is None:
            continue
        # the other tree goes towards the new node as far as it can
        while True:
            got = _extend(scene, other, grow[0][new], floor)
            if got is None:
                break
            if np.abs(other[0][got] - grow[0][new]).max() < 1e-9:
                a_path = _branch(grow, new)[::-1] + _branch(other, got)[1:]
                return a_path if k % 2 == 0 else a_path[::-1]
    return None


def _extend(scene: Scene, tree, target: np.ndarray, floor: float) -> int | None:
    nodes, parents = tree
    arr = np.array(nodes)
    i = int(np.abs(arr - target).max(axis=1).argmin())
    step = target - arr[i]
    far = float(np.abs(step).max())
    q = target if far <= EXTEND else arr[i] + step * (EXTEND / far)
    if not scene.free(arr[i], q, floor):
        return None
    nodes.append(q)
    parents.append(i)
    return len(nodes) - 1


def _branch(tree, i: int) -> list[np.ndarray]:
    """The nodes from node i back to the tree's root."""
    nodes, parents = tree
    out = []
    while i != -1:
        out.append(nodes[i])
        i = parents[i]
    return out


def _shorten(scene: Scene, path: list[np.ndarray], floor: float) -> list[np.ndarray]:
    """Random shortcuts (seeded): two keyframes joined straight when that stays clear."""
    rng = np.random.default_rng(1)
    path = list(path)
    for _ in range(SHORTCUTS):
        if len(path) < 3:
            break
        i, j = sorted(rng.choice(len(path), 2, replace=False))
        if j - i > 1 and scene.free(path[i], path[j], floor):
            path = path[:i + 1] + path[j:]
    return path


def blocked(kitchen: Kitchen, agent: str, qs: list[np.ndarray], obj: str | None = None) -> str:
    """The part of the furniture the arm, and the item it holds (``obj``), go more than
    ENDPOINT_TOLERANCE into moving through keyframes ``qs`` ('' if none): for Cartesian
    legs, which must go where they go (into a shelf, down to the table), so no margin is
    asked for. An item may be as deep in a part as at either end and no deeper: it stands
    on its surface as it is lifted off it or set down (it hangs SAG low in the model)."""
    scene = Scene(kitchen, agent, obj)
    dense = np.concatenate([scene.dense(a, b) for a, b in zip(qs, qs[1:])] or [np.array(qs)])
    arm, item = scene.apart(dense)
    over = -ENDPOINT_TOLERANCE - arm                         # (N, parts): > 0 goes in
    if item is not None:
        allowed = np.minimum(np.minimum(item[0], item[-1]), 0.0) - ENDPOINT_TOLERANCE
        over = np.maximum(over, allowed - item)
    if over.max() <= 0:
        return ""
    return scene.names[int(np.unravel_index(over.argmax(), over.shape)[1])]


def drive_blocked(kitchen: Kitchen, agent: str, bases: np.ndarray, obj: str | None = None) -> str:
    """The part of the furniture a mobile ``agent`` drives into ('' if none): its base's
    box, its arm as it is now and the item it holds (``obj``), at each of ``bases`` (arm
    base positions along the drive, a few cm apart), more than ENDPOINT_TOLERANCE deep.
    The base ignores the fridge's door, as the arm does (:class:`simulator.world.Kitchen`)."""
    bases = np.atleast_2d(np.asarray(bases, float))
    scene = Scene(kitchen, agent, obj, bases)
    T = np.repeat(kitchen.base_transform(agent)[None], len(bases), axis=0)
    T[:, :3, 3] = bases
    d = scene.distances(np.repeat(kitchen.arm_q(agent)[None], len(bases), axis=0), T)
    body = kitchen.capdi_base
    if body is not None:
        cid = kitchen.cid
        half = np.asarray(p.getCollisionShapeData(body, -1, physicsClientId=cid)[0][3]) / 2
        offset = (np.asarray(p.getBasePositionAndOrientation(body, physicsClientId=cid)[0])
                  - np.asarray(kitchen.base_xyz[agent], float))
        c = bases + offset
        lo, hi = c - half, c + half                             # (N, 3)
        # boxes apart: the distance between them; overlapping: minus the least overlap
        gap = np.maximum(scene.lo[None] - hi[:, None], lo[:, None] - scene.hi[None])
        base = np.where((gap > 0).any(axis=2), np.linalg.norm(np.maximum(gap, 0), axis=2),
                        gap.max(axis=2))
        base[:, scene.arm_ignores] = np.inf
        d = np.minimum(d, base)
    if d.min() >= -ENDPOINT_TOLERANCE:
        return ""
    return scene.names[int(np.unravel_index(d.argmin(), d.shape)[1])]


def tool_points(kitchen: Kitchen, agent: str, qs: list[np.ndarray]) -> np.ndarray:
    """The tool points (world) of keyframes ``qs``."""
    T = kitchen.base_transform(agent)
    F = kitchen.mounts[agent].model.fk(np.array(qs))
    return F[:, :3, 3] @ T[:3, :3].T + T[:3, 3]
