"""Carrying an item over the other items: where they stand, whether a path hits them, and a
path that does not.

The items are the obstacles the arms' motions must respect (arm links pass through them,
see :mod:`simulator.world`; a detour is also checked against the furniture, by
:func:`simulator.carry_paths.blocked`, where it is chosen: :mod:`simulator.manipulation`). Items standing on
a surface count, and so do the places where running tasks will put their items down
(``kitchen.reserved``, set by the executor), so a carry planned before a neighbour's item
arrives still passes over it.

Footprints are exact in xy: a box is a rectangle at its heading, a cylinder a circle; the
carried item keeps the heading it has when the carry is planned (a top-down grasp does not
turn it much) and stands upright (it is held level: :func:`simulator.grip.hold_level`). A
carried item (centre at the tool point) hits an obstacle at a path point
when its footprint comes within ``SIDE_GAP`` of the obstacle's and its bottom is less than
``GAP`` above the obstacle's top. The approach legs out of the pick and into the place are
not checked: neighbours there stand where the slot layout put them, and nothing else can
be done there.
"""
from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

GAP = 0.02     # m kept above any other item
SIDE_GAP = 0.01  # m kept beside any other item (items are put down to ~1 cm of their aim)
SLOPE = 1.0    # rise per metre of travel of the lowest clear profile (45°)
STEP = 0.02    # m between path points


class Footprint(NamedTuple):
    """A box's rectangle (``half`` = its two half extents) or a cylinder's circle
    (``half`` = (radius,)), at heading ``yaw``."""
    half: tuple[float, ...]
    yaw: float

    @property
    def round(self) -> bool:
        return len(self.half) == 1


class Obstacle(NamedTuple):
    name: str
    xy: np.ndarray
    top: float
    shape: Footprint


def footprint(kitchen: Any, name: str) -> Footprint:
    """The item's footprint at its current heading."""
    spec = kitchen.specs[name]
    x, y, z, w = kitchen.object_pose(name)[1]
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    if spec.shape == "cylinder":
        return Footprint((spec.size[0],), 0.0)
    return Footprint((spec.size[0] / 2, spec.size[1] / 2), yaw)


def obstacles(kitchen: Any, obj: str, reserved: bool = True) -> list[Obstacle]:
    """Every other item standing on a surface (a carried one moves away), and every
    reserved put-down place unless ``reserved`` is False."""
    out = []
    for other in kitchen.objects:
        if other == obj:
            continue
        places = []
        if kitchen.surface_of(other) is not None:
            places.append(np.asarray(kitchen.object_pose(other)[0], float))
        if reserved and other in kitchen.reserved:
            places.append(np.asarray(kitchen.reserved[other], float))
        shape = footprint(kitchen, other)
        out += [Obstacle(other, p[:2], float(p[2]) + kitchen.specs[other].height / 2, shape)
                for p in places]
    return out


def _axes(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s], [-s, c]])


def _within(centres: np.ndarray, a: Footprint, o_xy: np.ndarray, b: Footprint,
            gap: float) -> np.ndarray:
    """Whether footprint ``a`` at each of ``centres`` (N, 2) comes within ``gap`` of ``b``
    at ``o_xy``: circles by distance, a circle and a rectangle by the nearest point of the
    rectangle, two rectangles by separating axes (the second one grown by ``gap``)."""
    d = o_xy[None, :] - centres
    if a.round and b.round:
        return np.linalg.norm(d, axis=1) < a.half[0] + b.half[0] + gap
    if a.round or b.round:
        box, r, sign = (b, a.half[0], -1.0) if a.round else (a, b.half[0], 1.0)
        local = (sign * d) @ _axes(box.yaw).T
        nearest = np.clip(local, -np.array(box.half), np.array(box.half))
        return np.linalg.norm(local - nearest, axis=1) < r + gap
    ua, ub = _axes(a.yaw), _axes(b.yaw)
    ha, hb = np.array(a.half), np.array(b.half) + gap
    near = np.ones(len(centres), bool)
    for u in (*ua, *ub):
        ra = np.abs(ua @ u) @ ha
        rb = np.abs(ub @ u) @ hb
        near &= np.abs(d @ u) <= ra + rb
    return near


def _need(kitchen: Any, obj: str, points: np.ndarray, obs: list[Obstacle]) -> np.ndarray:
    """Lowest centre height at which ``obj`` clears the obstacles at each point (-inf where
    none is near). O(N · K)."""
    shape = footprint(kitchen, obj)
    half_h = kitchen.specs[obj].height / 2
    need = np.full(len(points), -np.inf)
    for o in obs:
        near = _within(points[:, :2], shape, o.xy, o.shape, SIDE_GAP)
        need[near] = np.maximum(need[near], o.top + GAP + half_h)
    return need


def _off_legs(points: np.ndarray, legs: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """Points more than 1 cm from every leg (segment)."""
    keep = np.ones(len(points), bool)
    for p, q in legs:
        p, q = np.asarray(p, float), np.asarray(q, float)
        d = q - p
        t = np.clip((points - p) @ d / max(float(d @ d), 1e-12), 0.0, 1.0)
        keep &= np.linalg.norm(points - (p + t[:, None] * d), axis=1) > 0.01
    return keep


def collisions(kitchen: Any, obj: str, points: np.ndarray,
               legs: list[tuple[np.ndarray, np.ndarray]]) -> list[str]:
    """Names of the items the carried ``obj`` would hit along ``points`` (its centre),
    off the approach ``legs`` (segments out of the pick and into the place)."""
    points = np.asarray(points, float)
    check = _off_legs(points, legs)
    hit = []
    for o in obstacles(kitchen, obj):
        low = points[:, 2] < _need(kitchen, obj, points, [o]) - 1e-6
        if np.any(low & check):
            hit.append(o.name)
    return sorted(set(hit))


def legs_of(pick: np.ndarray, pick_entry: np.ndarray, place_entry: np.ndarray,
            place: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The approach legs that are not checked: out of a pick / into a place along its
    approach, and, for a top-down one, the whole column above it (rising straight up
    between close neighbours cannot touch them)."""
    legs = []
    for at, entry in ((pick, pick_entry), (place, place_entry)):
        at, entry = np.asarray(at, float), np.asarray(entry, float)
        top_down = np.allclose(at[:2], entry[:2], atol=1e-6)
        legs.append((at, at + np.array([0.0, 0.0, 1.0])) if top_down else (at, entry))
    return legs


def detours(kitchen: Any, obj: str, a: np.ndarray, b: np.ndarray,
            legs: list[tuple[np.ndarray, np.ndarray]] = (),
            reach: float = 0.15, directions: int = 8) -> list[np.ndarray]:
    """Clear paths from ``a`` to ``b``, lowest first: :func:`envelope` straight across, and
    through a point ``reach`` from b (at b's height, ``directions`` headings), so that the
    item can come in to its place from a side where nothing stands."""
    ways = [envelope(kitchen, obj, a, b, legs)]
    for k in range(directions):
        th = 2 * np.pi * k / directions
        via = b + reach * np.array([np.cos(th), np.sin(th), 0.0])
        first = envelope(kitchen, obj, a, via, legs)
        second = envelope(kitchen, obj, via, b, legs)
        ways.append(np.concatenate([first, second[1:]]))
    return sorted(ways, key=lambda w: (round(float(w[:, 2].max()), 3), len(w)))


def envelope(kitchen: Any, obj: str, a: np.ndarray, b: np.ndarray,
             legs: list[tuple[np.ndarray, np.ndarray]] = (), slope: float = SLOPE) -> np.ndarray:
    """The lowest path from ``a`` to ``b`` (points ~STEP apart) that passes over the
    obstacles: over the straight line in xy, each point at least at every obstacle's
    clearing height less ``slope`` × the distance to where that height is needed, and at
    least on the straight line from a to b. Where the clearing height exceeds an end's,
    the path rises (or comes down) vertically there. Nothing is needed on the ``legs``.
    O(N² + N · K) for N points."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(1, int(np.ceil(np.linalg.norm(b[:2] - a[:2]) / STEP)))
    t = np.arange(n + 1)[:, None] / n
    pts = a + (b - a) * t
    need = _need(kitchen, obj, pts, obstacles(kitchen, obj))
    need[~_off_legs(pts, list(legs))] = -np.inf
    s = np.linalg.norm(pts[:, :2] - a[:2], axis=1)
    z = pts[:, 2].copy()
    if np.isfinite(need).any():
        cone = need[None, :] - slope * np.abs(s[:, None] - s[None, :])
        z = np.maximum(z, cone.max(axis=1))
    pts[:, 2] = z
    out = [a] if z[0] > a[2] + 1e-9 else []
    out += list(pts)
    if z[-1] > b[2] + 1e-9:
        out.append(b)
    # points filled in between two samples can fall inside a footprint's edge that
    # neither sample was in: lift them too
    dense = _dense(np.array(out))
    need = _need(kitchen, obj, dense, obstacles(kitchen, obj))
    need[~_off_legs(dense, list(legs))] = -np.inf
    dense[:, 2] = np.maximum(dense[:, 2], need)
    return dense


def _dense(points: np.ndarray) -> np.ndarray:
    """The polyline with points at most STEP apart (vertical legs included)."""
    out = [points[0]]
    for p, q in zip(points[:-1], points[1:]):
        k = max(1, int(np.ceil(np.linalg.norm(q - p) / STEP)))
        out += list(p + (q - p) * (np.arange(1, k + 1)[:, None] / k))
    return np.array(out)
