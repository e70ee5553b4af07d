"""Put the groceries where they really are before an execution starts.

The kitchen is built with every item in the grocery box (:mod:`simulator.world`). After an
execution has put them away, the next one must start from there: started from the box, it
"unpacks" items that are really in the cupboards, and whoever records its outcome records
moves that never happened. :func:`place` takes where each item is (object -> surface name,
e.g. from a knowledge base) and puts every item that is not in the box at a free resting
place on its surface: upright, at rest (teleported, zero velocity), then lets the scene
settle for SETTLE_STEPS so that contact points (:meth:`Kitchen.surface_of`) say so before
the first task runs. One of the six groceries in (or on) the box stays where the kitchen
built it; an item the kitchen is built with beyond them (a user's object) starts aside, and
is put on the box like on any other surface.

Where on the surface, in this order (the first free spot wins):

1. the item's slots of the named locations on that surface (:data:`motion.SLOTS`, those
   whose :data:`motion.SURFACE_OF_LOCATION` is the surface; only the named location's when
   the start names one, e.g. ``table_center``): the recipe's own placing puts it there, so
   the robots are known to reach it;
2. the other items' slots on that surface (at the named location only, if one is named);
3. a grid of spots GRID_STEP apart inside the surface, nearest to the item's first slot
   first. A start naming ``table_center`` so keeps the item near the table's centre,
   where the robots declared for it reach: the pasta, its own slot there a few mm from the
   sink, went to its slot on the table's left part, out of M2's reach.

A spot is free when the item's footprint keeps EDGE_GAP inside the surface's rectangle and
the item standing there is SPOT_GAP clear of every body but the surface under it: cupboard
and fridge walls, the sink and the cooker plates and the tap on the table, the box's walls,
the robots, and the items put there before (pybullet distance queries, so the real shapes
count, not a list of obstacles kept here). Items are placed in the kitchen's order, whatever
the mapping's order, so the choice is deterministic. A surface the kitchen does not have, or
no free spot, raises :class:`PlacementError` naming the item and the surface.

Items the run does not move (``optional``: put away by an earlier execution, say) are placed
after the others, so they never take a spot one that is moved needs; one the kitchen cannot
place (a surface it does not have, no free spot, an item it does not have) is set aside on
the floor out of every robot's reach instead of refusing the run: it stands nowhere the run
goes, and it is where it really is that matters to no task of this run.

Cost: per item up to C candidate spots (about area / GRID_STEP², ~3000 on the table), each
cheap rectangle tests first, then one distance query against each of the kitchen's B bodies
(~45) only for a spot inside the surface: O(C·B) queries in the worst case (no free spot),
B when the first slot is free (the usual case); then SETTLE_STEPS physics steps in all.
"""
from __future__ import annotations

import math
from collections.abc import Collection, Mapping

import pybullet as p

from simulator import motion
from simulator.world import Kitchen

SPOT_GAP = 0.01      # m kept between a placed item and anything else
EDGE_GAP = 0.02      # m kept inside a surface's rectangle (shelves' walls stand at its edges)
GRID_STEP = 0.02     # m between the fallback spots
DROP = 0.001         # m above the surface an item is let go at (as the kitchen builds the box)
SETTLE_STEPS = 30    # physics steps (0.5 s) for the placed items to touch down and rest
UPRIGHT = 5.0        # degrees from upright a settled item may lean (it stands on a flat top)
IN_BOX = "box"       # the surface the kitchen builds the items on: they stay there
ASIDE_XY = (6.0, 6.0)  # m: where set-aside items stand on the floor, 0.3 m apart along x
# Named locations a start may give instead of a surface: the kitchen's places
# (motion.SURFACE_OF_LOCATION) and the two halves of the box (planner/scenarios/kitchen.json).
LOCATION_SURFACE = {**motion.SURFACE_OF_LOCATION, "box_west": IN_BOX, "box_east": IN_BOX}


class PlacementError(ValueError):
    """An item cannot be placed where the start says (unknown surface, or no free spot)."""


def surface_named(kitchen: Kitchen, name: str) -> str | None:
    """The kitchen's surface for ``name`` (a surface, or a named location on one), or None."""
    if name in kitchen.surfaces:
        return name
    surface = LOCATION_SURFACE.get(name)
    return surface if surface in kitchen.surfaces else None


def place(kitchen: Kitchen, start: Mapping[str, str],
          optional: Collection[str] = ()) -> dict[str, str]:
    """Put every item of ``start`` (object -> surface or named location) that is not in the
    box at a free spot on its surface, upright, and let the scene settle; returns the items
    placed -> their surface, and ``"aside"`` for an ``optional`` one set aside (empty:
    nothing was touched, no physics step was taken). PlacementError for an unknown item or
    surface, no free spot, or an item that did not come to rest standing on its surface,
    unless the item is ``optional`` (see the module's docstring)."""
    needed = {o: w for o, w in start.items() if o not in optional}
    spare = {o: w for o, w in start.items() if o in optional and o in kitchen.objects}
    targets = _targets(kitchen, needed)
    for obj, (surface, location) in targets.items():
        _put(kitchen, obj, _free_spot(kitchen, obj, surface, location))
    aside: list[str] = []
    for obj in kitchen.objects:
        if obj not in spare:
            continue
        try:
            target = _targets(kitchen, {obj: spare[obj]}).get(obj)  # None: in the box
            if target is not None:
                _put(kitchen, obj, _free_spot(kitchen, obj, *target))
                targets[obj] = target
        except PlacementError:
            _set_aside(kitchen, obj, len(aside))
            aside.append(obj)
    if targets:
        for _ in range(SETTLE_STEPS):
            kitchen.step()
    placed = {}
    for obj, (surface, _) in targets.items():
        # a spot is chosen to be free and flat, so this only catches a kitchen changed
        # under the slot layout; better a clear error than a run from a fallen item
        if kitchen.surface_of(obj) == surface and kitchen.tilt_of(obj) <= UPRIGHT:
            placed[obj] = surface
        elif obj in spare:
            _set_aside(kitchen, obj, len(aside))
            aside.append(obj)
        else:
            raise PlacementError(f"{obj}: did not come to rest standing on {surface!r}")
    return {**placed, **{obj: "aside" for obj in aside}}


def _set_aside(kitchen: Kitchen, obj: str, index: int) -> None:
    x, y = ASIDE_XY
    _put(kitchen, obj, (x + 0.3 * index, y, kitchen.specs[obj].height / 2 + DROP))


def _targets(kitchen: Kitchen, start: Mapping[str, str]) -> dict[str, tuple[str, str | None]]:
    """Items to place -> (surface, named location or None), in the kitchen's order."""
    unknown = sorted(set(start) - set(kitchen.objects))
    if unknown:
        raise PlacementError(f"{unknown[0]}: not an item of the kitchen "
                             f"(known: {', '.join(kitchen.objects)})")
    out = {}
    for obj in kitchen.objects:
        if obj not in start:
            continue
        surface = surface_named(kitchen, start[obj])
        if surface is None:
            raise PlacementError(f"{obj}: the kitchen has no surface {start[obj]!r} "
                                 f"(known: {', '.join(sorted(kitchen.surfaces))})")
        if surface != IN_BOX or obj in kitchen.extra_objects:  # an added item is built aside
            out[obj] = (surface, start[obj] if start[obj] != surface else None)
    return out


def candidates(kitchen: Kitchen, obj: str, surface: str,
               location: str | None = None) -> list[tuple[float, float]]:
    """Spots (x, y) to try for ``obj`` on ``surface``, best first, without repeats (see the
    module's docstring for the order)."""
    places = [loc for loc, s in motion.SURFACE_OF_LOCATION.items() if s == surface]
    if location in places:  # the start names it: only its slots, then the spots nearest
        places = [location]
    own = [motion.SLOTS[loc][obj] for loc in places if obj in motion.SLOTS.get(loc, {})]
    others = [xy for loc in places for o, xy in motion.SLOTS.get(loc, {}).items() if o != obj]
    out = list(dict.fromkeys(own + others))
    x0, x1, y0, y1 = kitchen.surfaces[surface].rect
    ax, ay = out[0] if out else ((x0 + x1) / 2, (y0 + y1) / 2)
    # grid anchored on the first spot, so its neighbours are tried in steps from it
    nx = range(-math.ceil((ax - x0) / GRID_STEP), math.ceil((x1 - ax) / GRID_STEP) + 1)
    ny = range(-math.ceil((ay - y0) / GRID_STEP), math.ceil((y1 - ay) / GRID_STEP) + 1)
    grid = sorted(((i, j) for i in nx for j in ny),
                  key=lambda ij: (ij[0] ** 2 + ij[1] ** 2, ij[0], ij[1]))
    seen = {(round(x, 6), round(y, 6)) for x, y in out}
    for i, j in grid:
        xy = (round(ax + i * GRID_STEP, 6), round(ay + j * GRID_STEP, 6))
        if xy not in seen:
            seen.add(xy)
            out.append(xy)
    return out


def _free_spot(kitchen: Kitchen, obj: str, surface: str,
               location: str | None) -> tuple[float, float, float]:
    surf = kitchen.surfaces[surface]
    z = surf.z + kitchen.specs[obj].height / 2 + DROP
    for x, y in candidates(kitchen, obj, surface, location):
        if _inside(kitchen, surf.rect, obj, x, y) and _clear(kitchen, obj, (x, y, z), surface):
            return x, y, z
    raise PlacementError(f"{obj}: no free spot on {surface!r}")


def _half_extents(kitchen: Kitchen, obj: str) -> tuple[float, float]:
    """Half the footprint along x and y, standing upright at heading 0 (as built)."""
    spec = kitchen.specs[obj]
    if spec.shape == "cylinder":
        return spec.size[0], spec.size[0]
    return spec.size[0] / 2, spec.size[1] / 2


def _inside(kitchen: Kitchen, rect: tuple[float, float, float, float], obj: str, x: float,
            y: float) -> bool:
    hx, hy = _half_extents(kitchen, obj)
    x0, x1, y0, y1 = rect
    return (x0 + EDGE_GAP + hx <= x <= x1 - EDGE_GAP - hx
            and y0 + EDGE_GAP + hy <= y <= y1 - EDGE_GAP - hy)


def _clear(kitchen: Kitchen, obj: str, xyz: tuple[float, float, float], surface: str) -> bool:
    """Whether ``obj`` standing at ``xyz`` is SPOT_GAP clear of every body but itself and
    the surface under it. It is put there to measure (it is only ever moved on from here)."""
    _put(kitchen, obj, xyz)
    body, under = kitchen.objects[obj], kitchen.surface_body[surface]
    for i in range(p.getNumBodies(physicsClientId=kitchen.cid)):
        other = p.getBodyUniqueId(i, physicsClientId=kitchen.cid)
        # distance queries ignore collision filters: robots count though their links pass
        # through items in the physics (an item inside an arm's column is no place to start)
        if other not in (body, under) and p.getClosestPoints(
                body, other, SPOT_GAP, physicsClientId=kitchen.cid):
            return False
    return True


def _put(kitchen: Kitchen, obj: str, xyz: tuple[float, float, float]) -> None:
    body = kitchen.objects[obj]
    p.resetBasePositionAndOrientation(body, [float(c) for c in xyz], (0.0, 0.0, 0.0, 1.0),
                                      physicsClientId=kitchen.cid)
    p.resetBaseVelocity(body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=kitchen.cid)
