"""Carried items and arms that go into the furniture, measured while a run executes.

The motions are planned clear of the furniture (:mod:`simulator.carry_paths`,
:mod:`simulator.ways_in`) against a model of it (boxes, links as spheres, the item as a
cylinder), and a carry that still went through a cupboard's wall or a shelf would end where
it should. This is what the physics says: after every step, each running task's held
item and its agents' arm links (past the base column, which stands on its mount) are
checked for contacts with the static furniture (the fridge's door too, for items; arms do
not collide with the door, see :class:`simulator.world.Kitchen`). Contact points are the
step's own (``getContactPoints``: no extra collision query), so the check costs little and
changes nothing in the run; CAPDI's base, static as the furniture is (no contacts), is
measured by distance to the parts it overlaps. Per task, the deepest penetration is kept on its record
(:attr:`simulator.results.TaskRecord.penetration`); it does not fail the task (the item's
place and posture decide that), it makes the run's record say what happened on the way.
"""
from __future__ import annotations

from collections.abc import Mapping

import pybullet as p

from simulator.results import TaskRecord, rounded
from simulator.world import Kitchen

# m: contacts shallower than this are touching, not penetrating (an item set down on its
# shelf or standing on the table as it is grasped: at most ~1 mm in the paper runs).
TOLERANCE = 0.003


class FurnitureWatch:
    """Records, per running task, the deepest penetration of its held item and arms into
    the furniture (see the module doc)."""

    def __init__(self, kitchen: Kitchen) -> None:
        self.kitchen = kitchen
        self.parts = dict(kitchen.part_names)
        self._arm_parts = {b: n for b, n in self.parts.items() if b != kitchen.door}
        self._links = {body: _link_names(kitchen, agent, body)
                       for agent, body in kitchen.robots.items()}

    def check(self, now: float, records: Mapping[str, TaskRecord], active,
              owner: Mapping[str, str]) -> None:
        """After a physics step at time ``now``: ``active`` are the running tasks' ids,
        ``owner`` maps each agent to the task using it."""
        k = self.kitchen
        for tid in active:
            rec = records[tid]
            if rec.object in k.held:
                self._contacts(rec, now, k.objects[rec.object], rec.object, self.parts)
        for agent, tid in owner.items():
            if tid in active:
                self._contacts(records[tid], now, k.robots[agent], agent, self._arm_parts)
                if k.mounts[agent].mobile and k.capdi_base is not None:
                    self._base(records[tid], now, agent)

    def _base(self, rec: TaskRecord, now: float, agent: str) -> None:
        """CAPDI's base: static, as the furniture is, so the physics makes no contacts
        between them; measured by distance to the parts its box overlaps (few: one AABB
        query)."""
        k = self.kitchen
        lo, hi = p.getAABB(k.capdi_base, physicsClientId=k.cid)
        for body, _ in p.getOverlappingObjects(lo, hi, physicsClientId=k.cid) or ():
            part = self._arm_parts.get(body)
            if part is None:
                continue
            for c in p.getClosestPoints(k.capdi_base, body, 0.0, physicsClientId=k.cid):
                if -c[8] > TOLERANCE:
                    note(rec, now, part, f"{agent} base", -c[8])

    def _contacts(self, rec: TaskRecord, now: float, body: int, who: str,
                  parts: Mapping[int, str]) -> None:
        for c in p.getContactPoints(bodyA=body, physicsClientId=self.kitchen.cid):
            part = parts.get(c[2])
            depth = -c[8]
            if part is None or depth <= TOLERANCE:
                continue
            by = self._links[body][c[3]] if body in self._links else who
            note(rec, now, part, by, depth)


def _link_names(kitchen: Kitchen, agent: str, body: int) -> dict[int, str]:
    """Link index -> "M1 link6": the agent and the link as its URDF names it."""
    cid = kitchen.cid
    return {j: f"{agent} {p.getJointInfo(body, j, physicsClientId=cid)[12].decode()}"
            for j in range(p.getNumJoints(body, physicsClientId=cid))}


def note(rec: TaskRecord, now: float, part: str, by: str, depth: float) -> None:
    """Keep ``depth`` (m) into ``part`` by ``by`` (an item, or an agent's link) on ``rec``:
    the deepest of each (by, part) in ``contacts``, deepest first, and the deepest of all
    with when it was."""
    pen = rec.penetration
    if pen is None:
        pen = rec.penetration = {"depth": 0.0, "part": "", "by": "", "time": None,
                                 "contacts": []}
    depth = rounded(depth)
    same = next((c for c in pen["contacts"] if c["by"] == by and c["part"] == part), None)
    if same is None:
        pen["contacts"].append({"by": by, "part": part, "depth": depth})
    elif depth > same["depth"]:
        same["depth"] = depth
    pen["contacts"].sort(key=lambda c: (-c["depth"], c["by"], c["part"]))
    if depth > pen["depth"]:
        pen.update(depth=depth, part=part, by=by, time=rounded(now))
