"""Kinematic and dynamic models of the kitchen's arms (paper section 4.1, Fig. 3).

Pure numpy: forward kinematics and the geometric Jacobian from classic (standard)
Denavit-Hartenberg rows, vectorized over any leading batch shape so that reachability maps
can be built from millions of sampled configurations at once.

Sources
-------
* MICO: Kinova, "DH Parameters of Mico", v1.0.1 (2013): D1 0.2755, D2 0.2900, D3 0.1233,
  D4 = D5 0.0741, D6 0.1600, e2 0.0070 m, 60 degree wrist (aa = 30 degrees), and the
  derived offsets d4b, d5b, d6b below. The same table appears in P. Corke's Robotics
  Toolbox ``mdl_mico.m`` (checked with the search tool). Specs: about 0.7 m reach, payload
  2.1 kg mid-range / 1.3 kg at full reach (we use the conservative 1.3 kg), end-effector
  speed 0.2 m/s, two-finger KG-2 gripper (0.175 m max aperture).
* CAPDI's arm: we chose a JACO-like 6-DOF arm with the same 60 degree wrist and Kinova's
  JACO lengths (D2 0.4100, D3 0.2073, e2 0.0098 m; wrist and hand as the MICO), payload
  1.6 kg at full reach. It rides on CAPDI's wheeled base (see :func:`kitchen_mounts`).

Joint angles ``q`` are DH angles minus ``dh[:, 3]`` (theta = q + theta_offset); the offsets
follow Kinova's physical-angle convention (theta2 = q2 - 90 deg, theta3 = q3 + 90 deg,
theta5 = q5 - 180 deg) so that the published limits of joints 2 and 3 apply directly.
Limits of the continuous joints are bounded to one turn (±pi), which covers every pose.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

__all__ = ["ArmModel", "AgentMount", "MICO", "CAPDI_ARM", "MODELS", "kitchen_mounts"]


@dataclass(frozen=True, eq=False)
class ArmModel:
    """A serial arm given by classic DH rows ``[a, alpha, d, theta_offset]``."""

    name: str
    dh: np.ndarray
    joint_lower: np.ndarray
    joint_upper: np.ndarray
    max_joint_velocity: np.ndarray
    max_joint_effort: np.ndarray
    payload: float
    gripper_opening: float
    max_wrist_torque: float
    max_speed: float
    link_mass: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def dof(self) -> int:
        return int(self.dh.shape[0])

    @property
    def reach(self) -> float:
        """Upper bound on the distance from the base to the tool point (sum of link lengths)."""
        return float(np.sum(np.abs(self.dh[:, 0])) + np.sum(np.abs(self.dh[:, 2])))

    @property
    def reach_from_shoulder(self) -> float:
        """Upper bound on the shoulder-to-wrist-centre distance (links 2..n-1)."""
        return float(np.sum(np.abs(self.dh[1:-1, 0])) + np.sum(np.abs(self.dh[1:-1, 2])))

    @cached_property
    def _dh_constants(self) -> tuple[np.ndarray, ...]:
        """``(a, offset, cos alpha, sin alpha, template)``: the template holds the entries of
        each ``A_i`` that do not depend on ``q`` (frames run thousands of times per task)."""
        a, alpha, d, offset = (self.dh[:, k].copy() for k in range(4))
        ca = np.array([math.cos(x) for x in alpha])
        sa = np.array([math.sin(x) for x in alpha])
        template = np.zeros((self.dof, 4, 4))
        template[:, 2, 1], template[:, 2, 2] = sa, ca
        template[:, 2, 3], template[:, 3, 3] = d, 1.0
        return a, offset, ca, sa, template

    def frames(self, q: np.ndarray) -> np.ndarray:
        """All DH frames ``T_0 .. T_n`` in the base frame: (..., n) -> (..., n+1, 4, 4).

        ``A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)``; O(n) matrix products per configuration,
        vectorized over the batch.
        """
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != self.dof:
            raise ValueError(f"{self.name}: q has {q.shape[-1]} joints, model has {self.dof}")
        a, offset, ca, sa, template = self._dh_constants
        theta = q + offset
        ct, st = np.cos(theta), np.sin(theta)
        A = np.empty(q.shape + (4, 4))
        A[...] = template
        A[..., 0, 0] = ct
        A[..., 0, 1] = -st * ca
        A[..., 0, 2] = st * sa
        A[..., 0, 3] = a * ct
        A[..., 1, 0] = st
        A[..., 1, 1] = ct * ca
        A[..., 1, 2] = -ct * sa
        A[..., 1, 3] = a * st
        F = np.empty(q.shape[:-1] + (self.dof + 1, 4, 4))
        F[..., 0, :, :] = np.eye(4)
        for i in range(self.dof):
            np.matmul(F[..., i, :, :], A[..., i, :, :], out=F[..., i + 1, :, :])
        return F

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Tool frame in the base frame: (..., n) -> (..., 4, 4)."""
        return self.frames(q)[..., -1, :, :]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian of the tool point, base frame: (..., n) -> (..., 6, n).

        Rows 0-2 linear velocity, rows 3-5 angular velocity; column i is
        ``[z_{i-1} x (p_n - p_{i-1}); z_{i-1}]`` for revolute joints. O(n) per configuration.
        """
        return self.jacobian_from_frames(self.frames(q))

    @staticmethod
    def jacobian_from_frames(F: np.ndarray) -> np.ndarray:
        """The geometric Jacobian from precomputed :meth:`frames` (saves one FK pass)."""
        z = F[..., :-1, :3, 2]                          # (..., n, 3)
        d = F[..., -1:, :3, 3] - F[..., :-1, :3, 3]     # (..., n, 3)
        J = np.empty(F.shape[:-3] + (6, F.shape[-3] - 1))
        J[..., 0, :] = z[..., 1] * d[..., 2] - z[..., 2] * d[..., 1]  # z x d written out:
        J[..., 1, :] = z[..., 2] * d[..., 0] - z[..., 0] * d[..., 2]  # np.cross is slow
        J[..., 2, :] = z[..., 0] * d[..., 1] - z[..., 1] * d[..., 0]
        J[..., 3:, :] = np.swapaxes(z, -1, -2)
        return J

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return np.all((q >= self.joint_lower - tol) & (q <= self.joint_upper + tol), axis=-1)


def _kinova_6dof(name: str, D: tuple[float, ...], e2: float, **specs) -> ArmModel:
    """Kinova's classic DH table for a 6-DOF arm with a 60 degree wrist (aa = 30 deg)."""
    D1, D2, D3, D4, D5, D6 = D
    aa = math.radians(30.0)
    k = math.sin(aa) / math.sin(2 * aa)
    d4b = D3 + k * D4
    d5b = k * D4 + k * D5
    d6b = k * D5 + D6
    # rows: a, alpha, d, theta_offset (offsets map Kinova's physical angles to DH angles)
    dh = np.array([
        [0.0, math.pi / 2, D1, 0.0],
        [D2, math.pi, 0.0, -math.pi / 2],
        [0.0, math.pi / 2, -e2, math.pi / 2],
        [0.0, 2 * aa, -d4b, 0.0],
        [0.0, 2 * aa, -d5b, -math.pi],
        [0.0, math.pi, -d6b, 0.0],
    ])
    # Joints 2 and 3 have hard stops (Kinova: 47-313 and 19-341 degrees); others continuous.
    lower = np.radians([-180.0, 47.0, 19.0, -180.0, -180.0, -180.0])
    upper = np.radians([180.0, 313.0, 341.0, 180.0, 180.0, 180.0])
    return ArmModel(name=name, dh=dh, joint_lower=lower, joint_upper=upper, **specs)


# Joint speed: Kinova specs 36 deg/s for the large actuators, 48 deg/s for the wrist.
_SPEED = np.radians([36.0, 36.0, 36.0, 48.0, 48.0, 48.0])

MICO = _kinova_6dof(
    "mico", (0.2755, 0.2900, 0.1233, 0.0741, 0.0741, 0.1600), 0.0070,
    max_joint_velocity=_SPEED,
    # Approximate: the wrist's K-58 actuators peak at 6.8 N·m; shoulder/elbow sized so the arm
    # holds its rated 1.3 kg at full reach plus its own weight (~20 N·m), with margin.
    max_joint_effort=np.array([25.0, 25.0, 25.0, 6.8, 6.8, 6.8]),
    payload=1.3, gripper_opening=0.175, max_wrist_torque=6.8, max_speed=0.20,
    link_mass=np.array([0.75, 0.85, 0.55, 0.35, 0.35, 0.50]),
)

CAPDI_ARM = _kinova_6dof(
    "capdi_arm", (0.2755, 0.4100, 0.2073, 0.0741, 0.0741, 0.1600), 0.0098,
    max_joint_velocity=_SPEED,
    # K-75+ shoulder/elbow peak 30.5 N·m, K-58 wrist 6.8 N·m (Kinova JACO2 specs; approximate).
    max_joint_effort=np.array([30.5, 30.5, 30.5, 6.8, 6.8, 6.8]),
    payload=1.6, gripper_opening=0.175, max_wrist_torque=6.8, max_speed=0.20,
    link_mass=np.array([0.75, 1.0, 0.7, 0.35, 0.35, 0.50]),
)

MODELS: dict[str, ArmModel] = {m.name: m for m in (MICO, CAPDI_ARM)}


@dataclass(frozen=True)
class AgentMount:
    """Where an agent's arm base stands in the kitchen (world frame, metres/radians).

    ``path`` is empty for fixed arms; for CAPDI it is the polyline of arm-base positions its
    wheeled base can drive along (consecutive points are segments), starting at ``base_xyz``.
    """

    agent: str
    model: ArmModel
    base_xyz: tuple[float, float, float]
    base_yaw: float
    path: tuple[tuple[float, float, float], ...] = ()

    @property
    def mobile(self) -> bool:
        return len(self.path) > 1

    def base_pose(self, base_xyz: tuple[float, float, float] | None = None) -> np.ndarray:
        """4x4 world transform of the arm base (optionally at another point of the path)."""
        x, y, z = self.base_xyz if base_xyz is None else base_xyz
        c, s = math.cos(self.base_yaw), math.sin(self.base_yaw)
        return np.array([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, z], [0, 0, 0, 1.0]])

    def path_samples(self, step: float = 0.05) -> np.ndarray:
        """Arm-base positions along the drivable path every ``step`` metres: (k, 3)."""
        if not self.mobile:
            return np.array([self.base_xyz], dtype=float)
        pts = [np.asarray(self.path[0], float)]
        for a, b in zip(self.path[:-1], self.path[1:]):
            a, b = np.asarray(a, float), np.asarray(b, float)
            n = max(1, int(math.ceil(np.linalg.norm(b - a) / step)))
            pts.extend(a + (b - a) * (i / n) for i in range(1, n + 1))
        return np.array(pts)


def kitchen_mounts(scenario: str = "kitchen-sim1") -> list[AgentMount]:
    """The agents of a kitchen scenario with their arm mounts (Fig. 3 layout).

    Reads base poses from ``planner/scenarios/kitchen.json`` through :mod:`simulator.layout`,
    so that coordinates live in one place.
    """
    from simulator.layout import mounts_for  # local import: layout reads the scenario file

    return mounts_for(scenario)
