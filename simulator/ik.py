"""Inverse kinematics for a grasp: tool point at a position, gripper along an approach axis.

The grasp is a 5-DOF target (the roll about the approach axis is free): the tool point
``p`` must reach ``target`` and the tool's z axis (the direction from wrist to fingers) must
equal ``approach``. We solve it with damped least squares (Levenberg-Marquardt style),

    dq = J^T (J J^T + lambda^2 I)^-1 e,   e = [target - p;  z x approach],

seeded by pybullet's own IK (when a seed is given) and by a few fixed joint configurations,
and we accept a solution only when forward kinematics confirms it within ``tol`` and the
joints are within their limits. pybullet's ``calculateInverseKinematics`` alone is not
accurate enough (known pitfall), hence the refinement. The Jacobian used here is the numpy
geometric Jacobian of :mod:`simulator.robot_models`, tested equal to pybullet's
``calculateJacobian``. Cost: O(iters * n^2) per seed.

IK is most of the simulator's wall time (the executor's motions, the handover policy's reach
tests), so the fixed seeds are refined side by side (:func:`_refine_all`: one vectorized step
for all of them; a target none of them reaches costs about a quarter of refining them one by
one). Every seed's iteration is the same as alone, bit for bit: the same products, and the
norms as the same dot products.
"""
from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from simulator.robot_models import ArmModel


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray
    position_error: float   # m, from forward kinematics
    axis_error: float       # rad, angle between tool z and the approach axis
    ok: bool


class _Chain:
    """Per-model constants of the DLS loop: the fixed seeds, the reach bound of the fast
    rejection."""

    def __init__(self, model: ArmModel) -> None:
        self.seeds = np.array(_seeds(model))
        self.shoulder = np.array([0.0, 0.0, model.dh[0, 2]])
        self.wrist = abs(model.dh[-1, 2])
        self.reach = model.reach_from_shoulder


_CHAINS: dict[ArmModel, _Chain] = {}


def _chain(model: ArmModel) -> _Chain:
    chain = _CHAINS.get(model)
    if chain is None:
        chain = _CHAINS[model] = _Chain(model)
    return chain


def _norm(v: np.ndarray) -> float:
    # what np.linalg.norm computes for a vector (sqrt of v.v), without its dispatch overhead
    return math.sqrt(v.dot(v))


def _norms(v: np.ndarray) -> np.ndarray:
    """:func:`_norm` of each row of ``(m, 3)``: matmul of a row by itself is the same dot
    product as ``v.dot(v)``; a sum of squares would round differently."""
    return np.sqrt(np.matmul(v[:, None, :], v[:, :, None])[:, 0, 0])


_YZX, _ZXY = np.array([1, 2, 0]), np.array([2, 0, 1])  # index permutations for z x a


def _errors(model: ArmModel, q: np.ndarray, target: np.ndarray,
            approach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Error vectors ``(..., 6)`` and all DH frames (reused for the Jacobian)."""
    F = model.frames(q)
    T = F[..., -1, :, :]
    e = np.empty(q.shape[:-1] + (6,))
    e[..., :3] = target - T[..., :3, 3]
    # z x approach written out (np.cross is slow on 3-vectors): (z1 a2 - z2 a1, ...)
    z = T[..., :3, 2]
    e[..., 3:] = z[..., _YZX] * approach[_ZXY] - z[..., _ZXY] * approach[_YZX]
    return e, F


def _seeds(model: ArmModel) -> list[np.ndarray]:
    # Deterministic spread of elbow-up configurations around joint 1; mid-range elsewhere.
    mid = (model.joint_lower + model.joint_upper) / 2
    seeds = []
    for q1 in np.linspace(-np.pi, np.pi, 6, endpoint=False):
        for q2, q3 in ((np.radians(150), np.radians(60)), (np.radians(200), np.radians(120)),
                       (np.radians(120), np.radians(180))):
            s = mid.copy()
            s[0], s[1], s[2] = q1, q2, q3
            seeds.append(s)
    return seeds


def _in_base(base_T: np.ndarray, target, approach) -> tuple[np.ndarray, np.ndarray]:
    """Target point and unit approach axis in the arm base's frame."""
    base_inv = np.linalg.inv(base_T)
    tgt = (base_inv @ np.append(np.asarray(target, float), 1.0))[:3]
    app = base_inv[:3, :3] @ (np.asarray(approach, float) / np.linalg.norm(approach))
    return tgt, app


def _beyond(chain: _Chain, tgt: np.ndarray, app: np.ndarray) -> bool:
    # The wrist centre must lie within the arm's extent from the shoulder.
    return bool(np.linalg.norm(tgt - app * chain.wrist - chain.shoulder) > chain.reach)


def out_of_reach(model: ArmModel, base_T: np.ndarray, target, approach) -> bool:
    """True when :func:`candidates` rejects the target at once (its wrist centre is beyond
    the arm's extent): then no seed can reach it. Cheap; lets callers that try many base
    poses skip the hopeless ones before setting anything up."""
    return _beyond(_chain(model), *_in_base(base_T, target, approach))


@dataclass(frozen=True)
class _Problem:
    """One IK call's target (arm base frame) and settings, shared by all its seeds."""

    model: ArmModel
    tgt: np.ndarray
    app: np.ndarray
    tol: float
    axis_tol: float
    iters: int
    damping: float
    axis_weight: float

    def W(self) -> np.ndarray:
        return np.diag([1.0, 1.0, 1.0] + [self.axis_weight] * 3)

    def result(self, q: np.ndarray) -> IKResult:
        """The FK-verified outcome of a refined configuration."""
        e, F = _errors(self.model, q, self.tgt, self.app)
        T = F[-1]
        pos_err = _norm(e[:3])
        axis_err = float(np.arccos(np.clip(T[:3, 2] @ self.app, -1.0, 1.0)))
        ok = (pos_err <= self.tol and axis_err <= self.axis_tol
              and bool(self.model.within_limits(q)))
        return IKResult(q, pos_err, axis_err, ok)


def _refine_all(pb: _Problem, seeds: np.ndarray) -> Iterator[IKResult]:
    """DLS from every seed ``(m, n)``, one vectorized step for all the seeds still going;
    yields the results in seed order, each once it and the ones before it are final (a
    caller stopping at the first good one does not wait for the rest). Each seed's
    iteration is what it would be alone (the same products and dot products)."""
    W, lam2I = pb.W(), pb.damping ** 2 * np.eye(6)
    tol, axis_tol, axis_weight = pb.tol, pb.axis_tol, pb.axis_weight
    m = len(seeds)
    done = seeds.copy()        # final configurations, a row per seed
    q = seeds.copy()           # the seeds still going ...
    going = np.arange(m)       # ... and which they are
    last = np.full(m, np.inf)
    final = np.zeros(m, dtype=bool)
    told = 0
    for k in range(pb.iters):
        e, F = _errors(pb.model, q, pb.tgt, pb.app)
        pos, ax = _norms(e[:, :3]), _norms(e[:, 3:])
        stop = (pos < tol * 0.1) & ((ax < axis_tol * 0.1) | (axis_weight < 1.0))
        if k % 10 == 0:  # stagnating far from the target: this seed's branch fails
            err = pos + 0.1 * axis_weight * ax
            stop |= (err > 0.5 * tol) & (err > last - 1e-5)
            last = err
        if stop.any():
            done[going[stop]], final[going[stop]] = q[stop], True
            keep = ~stop
            q, going, last, e, F = q[keep], going[keep], last[keep], e[keep], F[keep]
            while told < m and final[told]:
                yield pb.result(done[told].copy())
                told += 1
            if not len(q):
                return
        J = W @ pb.model.jacobian_from_frames(F)
        Jt = np.swapaxes(J, 1, 2)
        dq = (Jt @ np.linalg.solve(J @ Jt + lam2I, W @ e[..., None]))[..., 0]
        step = np.abs(dq).max(axis=1)
        big = step > 0.3
        if big.any():
            dq[big] *= (0.3 / step[big])[:, None]
        q = np.clip(q + dq, pb.model.joint_lower, pb.model.joint_upper)
    done[going] = q  # out of iterations
    for s in range(told, m):
        yield pb.result(done[s].copy())


def candidates(model: ArmModel, base_T: np.ndarray, target, approach, *,
               seed: np.ndarray | None = None, tol: float = 2e-3, axis_tol: float = 0.03,
               iters: int = 150, damping: float = 0.05,
               axis_weight: float = 1.0) -> Iterator[IKResult]:
    """Refine every seed by DLS; yield one :class:`IKResult` per seed (ok or not).

    ``base_T`` is the arm base's world transform, ``target``/``approach`` are in the world
    frame. ``ok`` tells whether the result is FK-verified within ``tol`` (m) and
    ``axis_tol`` (rad) and within the joint limits. Callers that also need collision-free
    solutions (reach) filter the ok ones. ``axis_weight`` < 1 lets the axis give way to the
    position (used for transit waypoints, where a tilted hand is fine).
    """
    chain = _chain(model)
    tgt, app = _in_base(base_T, target, approach)
    first = (np.clip(np.asarray(seed, float), model.joint_lower, model.joint_upper)
             if seed is not None else None)
    if _beyond(chain, tgt, app):  # fast rejection
        yield IKResult((chain.seeds[0] if first is None else first).copy(),
                       float("inf"), float("inf"), False)
        return
    pb = _Problem(model, tgt, app, tol, axis_tol, iters, damping, axis_weight)
    if first is not None:
        # alone: the caller's seed (the previous waypoint's solution) is usually the answer
        yield from _refine_all(pb, first[None])
    yield from _refine_all(pb, chain.seeds)


def solve(model: ArmModel, base_T: np.ndarray, target, approach, **kw) -> IKResult:
    """The first FK-verified solution, else the closest attempt (``ok`` False)."""
    best: IKResult | None = None
    for res in candidates(model, base_T, target, approach, **kw):
        if res.ok:
            return res
        if best is None or res.position_error < best.position_error:
            best = res
    assert best is not None
    return best
