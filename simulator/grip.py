"""The grip: grasping an item, holding it level, letting it go.

A grasp is a fixed constraint between the hand's tool link and the item, force-bounded
(GRIP_FORCE: a grip, not a weld, so a blocked item slips instead of being flung). The arms
are driven kinematically (:meth:`simulator.world.Kitchen.drive_arm`); the item is dynamic.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import pybullet as p

GRIP_FORCE = 500.0  # N
# How fast a held item is turned back upright in the hand (hold_level); the hand itself
# turns at most ~70 deg/s (MICO's wrist speed limit).
LEVEL_RATE = math.radians(120.0)


def grasp(kitchen: Any, agent: str, obj: str) -> int:
    """Fix the object to the tool link at their current relative pose (the gripper closes)."""
    body, link = kitchen.robots[agent], kitchen.tools[agent]
    ls = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=kitchen.cid)
    opos, oorn = p.getBasePositionAndOrientation(kitchen.objects[obj], physicsClientId=kitchen.cid)
    inv_pos, inv_orn = p.invertTransform(ls[4], ls[5])
    rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, opos, oorn)
    cid = p.createConstraint(body, link, kitchen.objects[obj], -1, p.JOINT_FIXED, (0, 0, 0),
                             rel_pos, (0, 0, 0), rel_orn, (0, 0, 0, 1),
                             physicsClientId=kitchen.cid)
    p.changeConstraint(cid, maxForce=GRIP_FORCE, physicsClientId=kitchen.cid)
    # What a robot holds moves with it, and robots do not collide with each other here (no
    # inter-robot collision avoidance, see simulator.world): nor do two held items.
    for other in kitchen.held:
        p.setCollisionFilterPair(kitchen.objects[obj], kitchen.objects[other], -1, -1, 0,
                                 physicsClientId=kitchen.cid)
    kitchen.held[obj] = cid
    return cid


def cannot_hold(kitchen: Any, agent: str, obj: str) -> str | None:
    """Why ``agent``'s hand cannot hold ``obj`` (wider than its gripper opens, heavier than
    its payload: the arm model's limits), or None. The grasp itself is a constraint that
    would hold anything, so this is where those limits count."""
    model, spec = kitchen.mounts[agent].model, kitchen.specs[obj]
    if spec.width > model.gripper_opening:
        return (f"{agent}'s gripper opens {model.gripper_opening} m: {obj} is "
                f"{spec.width} m wide")
    if spec.mass > model.payload:
        return f"{agent}'s payload is {model.payload} kg: {obj} weighs {spec.mass} kg"
    return None


def release(kitchen: Any, cid: int) -> None:
    """Open the gripper: remove the grasp; the item falls or rests where it is."""
    obj = next((o for o, c in kitchen.held.items() if c == cid), None)
    p.removeConstraint(cid, physicsClientId=kitchen.cid)
    if obj is None:
        return
    del kitchen.held[obj]
    kitchen.level.discard(obj)
    body = kitchen.objects[obj]
    # a held item can fall asleep in a slow move; asleep it would hang where it was let go
    p.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_WAKE_UP,
                     physicsClientId=kitchen.cid)
    for other in kitchen.objects.values():
        # a pair that overlaps now would be thrown apart: it stays without contact
        if other != body and not p.getClosestPoints(body, other, 0.0,
                                                    physicsClientId=kitchen.cid):
            p.setCollisionFilterPair(body, other, -1, -1, 1, physicsClientId=kitchen.cid)


def hold_level(kitchen: Any, obj: str) -> None:
    """From now until it is released, keep the held ``obj`` upright whatever the hand does.

    The arms reach with a 5-DOF grasp target and move between keyframes in joint space, so
    the hand tilts on the way (90 degrees where a top-down pick ends in a horizontal shelf
    place): a rigid grasp carried the milk on its side and the sugar upside down, and put
    them in the cupboards lying. Instead the grasp turns the item about its centre back to
    upright at LEVEL_RATE, every physics step (:func:`level_held`, run by
    :meth:`Kitchen.step`), keeping its heading: what a wrist that keeps a carton level does,
    and a stand-in for the regrasp a real arm would make between a top-down pick and a
    horizontal place. The motions start it once the item is lifted clear of where it stood,
    so a leaning item is not snapped upright among its neighbours."""
    if obj not in kitchen.held:
        raise ValueError(f"{obj!r} is not held")
    kitchen.level.add(obj)


def level_held(kitchen: Any, dt: float) -> None:
    """One step of :func:`hold_level` for every item held level, at most LEVEL_RATE x dt of
    turn. The grasp's target orientation for the item (hand pose x grasp frames) is turned
    towards upright, and so is the item itself: the kinematically driven arm's light tool
    link cannot make a heavy item follow a turning target exactly (the constraint solver
    moves the link, which the next step resets), and the item would trail it by several
    degrees. O(held items)."""
    turn = LEVEL_RATE * dt
    for obj in kitchen.level:
        cid = kitchen.held[obj]
        info = p.getConstraintInfo(cid, physicsClientId=kitchen.cid)
        hand = p.getLinkState(info[0], info[1], computeForwardKinematics=True,
                              physicsClientId=kitchen.cid)[5]
        # where the grasp holds the item: hand x parent frame x child frame^-1
        _, parent_world = p.multiplyTransforms((0, 0, 0), hand, (0, 0, 0), info[8])
        _, target = p.multiplyTransforms((0, 0, 0), parent_world, (0, 0, 0),
                                         p.invertTransform((0, 0, 0), info[9])[1])
        wanted = _toward_upright(target, turn)
        if wanted is not None:
            # the child frame that makes the grasp hold the item at `wanted`
            _, child = p.multiplyTransforms(
                (0, 0, 0), p.invertTransform((0, 0, 0), wanted)[1], (0, 0, 0), parent_world)
            p.changeConstraint(cid, jointChildFrameOrientation=child, maxForce=GRIP_FORCE,
                               physicsClientId=kitchen.cid)
        body = kitchen.objects[obj]
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=kitchen.cid)
        upright = _toward_upright(orn, turn)
        if upright is not None:
            lin, ang = p.getBaseVelocity(body, physicsClientId=kitchen.cid)
            p.resetBasePositionAndOrientation(body, pos, upright, physicsClientId=kitchen.cid)
            p.resetBaseVelocity(body, lin, ang, physicsClientId=kitchen.cid)


def _up_axis(orn) -> np.ndarray:
    return np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 2]


def _angle_from_vertical(z: np.ndarray) -> float:
    return math.acos(float(np.clip(z[2], -1.0, 1.0)))


def tilt(orn) -> float:
    """Radians between the vertical axis of a body at orientation ``orn`` (quaternion) and the
    world's: 0 standing upright."""
    return _angle_from_vertical(_up_axis(orn))


def _toward_upright(orn, max_turn: float):
    """``orn`` (quaternion) turned about a horizontal axis towards upright by at most
    ``max_turn`` rad (its heading kept), or None if it already is upright."""
    z = _up_axis(orn)
    angle = _angle_from_vertical(z)
    if angle < 1e-4:
        return None
    axis = np.array([z[1], -z[0], 0.0])  # z x world z: turning about it raises z
    norm = float(np.linalg.norm(axis))
    axis = np.array([1.0, 0.0, 0.0]) if norm < 1e-9 else axis / norm
    turn = p.getQuaternionFromAxisAngle(axis.tolist(), min(angle, max_turn))
    return p.multiplyTransforms((0, 0, 0), turn, (0, 0, 0), orn)[1]
