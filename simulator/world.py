"""The headless pybullet kitchen (paper section 4.1, Fig. 1 and Fig. 3).

Built once per :class:`Kitchen` from our own primitive boxes and generated URDFs: a table
with an induction cooker zone and a sink with an automated tap, a left cupboard (lower and
middle shelves), a right cupboard (middle shelf), a refrigerator whose door is a motorized
revolute joint, a cabinet (furniture: :mod:`simulator.furniture`), the grocery box with the
six items of Table 3 and any extra items it is built with (a user's objects:
:mod:`simulator.objects`), two depth cameras,
the three MICO arms and CAPDI (a wheeled base carrying an arm; the base is driven
kinematically along its path, which is omni-wheel motion without wheel dynamics).

Bodies are never removed (``removeBody`` leaks in pybullet); :meth:`Kitchen.reset` builds the
world again in a fresh physics client (bit-identical, about 0.1 s). Everything runs in ``p.DIRECT`` with a fixed time step,
so runs are deterministic.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pybullet as p

from simulator import furniture, grip, layout, urdf
from simulator.furniture import DOOR_MAX_FORCE, DOOR_MAX_VELOCITY, DOOR_OPEN  # noqa: F401
from simulator.objects import BOX_FLOOR, OBJECTS, START_XY, ObjectSpec
from simulator.robot_models import AgentMount

DT = 1.0 / 60.0   # s; stable for these masses (carried items are constrained) and fast


@dataclass(frozen=True)
class Surface:
    """A support surface: top height and the xy rectangle (xmin, xmax, ymin, ymax)."""

    name: str
    z: float
    rect: tuple[float, float, float, float]


@dataclass(frozen=True)
class Camera:
    name: str
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov_deg: float = 58.0
    width: int = 160
    height: int = 120
    near: float = 0.1
    far: float = 5.0

    def intrinsics(self) -> np.ndarray:
        """3x3 pinhole matrix K (square pixels, vertical field of view ``fov_deg``)."""
        f = self.height / 2 / math.tan(math.radians(self.fov_deg) / 2)
        return np.array([[f, 0, self.width / 2], [0, f, self.height / 2], [0, 0, 1.0]])


CAMERAS = (
    Camera("cam_left", (-1.3, -1.0, 2.0), (-0.3, 0.3, 0.8)),
    Camera("cam_right", (1.3, -1.0, 2.0), (0.3, 0.3, 0.8)),
)

CAPDI_BASE_SIZE = (0.30, 0.30)
# Where extra items are built (on the floor, 1.2 m apart along y), far from every robot
# and from where placement sets items aside (simulator.placement.ASIDE_XY)
EXTRA_XY, EXTRA_STEP = (-6.0, -6.0), 1.2


class Kitchen:
    """One pybullet world holding the whole kitchen; build once, :meth:`reset` to reuse."""

    def __init__(self, scenario: str = "kitchen-sim1",
                 extra_objects: Mapping[str, ObjectSpec] | None = None) -> None:
        """``extra_objects``: items beyond the six groceries (name -> spec, e.g. a user's
        object from the knowledge base: :func:`simulator.objects.spec_from_record`), built
        after them, set aside on the floor out of every robot's reach until
        :func:`simulator.placement.place` puts them where they are."""
        clash = sorted(set(extra_objects or {}) & set(OBJECTS))
        if clash:
            raise ValueError(f"extra_objects: {clash} are items of the kitchen already")
        self.scenario = scenario
        self.extra_objects: dict[str, ObjectSpec] = dict(extra_objects or {})
        self.specs: dict[str, ObjectSpec] = {**OBJECTS, **self.extra_objects}
        self.mounts: dict[str, AgentMount] = {m.agent: m for m in layout.mounts_for(scenario)}
        self.cid = p.connect(p.DIRECT)
        p.setGravity(0, 0, -9.81, physicsClientId=self.cid)
        p.setTimeStep(DT, physicsClientId=self.cid)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, numSolverIterations=10,
                                    physicsClientId=self.cid)
        floor = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=self.cid)
        self.floor = p.createMultiBody(0.0, floor, physicsClientId=self.cid)
        self.surfaces: dict[str, Surface] = {}
        self.surface_body: dict[str, int] = {}
        self.furniture: list[int] = []
        self.part_names: dict[int, str] = {}  # furniture body -> its part's name (reports)
        furniture.build_furniture(self)
        furniture.build_fridge(self)
        self.objects: dict[str, int] = {n: self._build_object(n, i - len(OBJECTS))
                                        for i, n in enumerate(self.specs)}
        self.robots: dict[str, int] = {}
        self.tools: dict[str, int] = {}
        self._joints: dict[str, list[int]] = {}
        self._rest: dict[str, np.ndarray] = {}
        self._efforts: dict[str, list[float]] = {}
        self.capdi_base: int | None = None
        for mount in self.mounts.values():
            self._build_robot(mount)
        # Arms do not collide with each other in the physics: the planner gives no
        # inter-robot collision avoidance, and jammed arms would only stall the run.
        bodies = list(self.robots.values()) + ([self.capdi_base] if self.capdi_base else [])
        for i, a in enumerate(bodies):
            # nor with the fridge's flap door (M1's elbow sits in its sweep when at home)
            for la in range(-1, 7):
                p.setCollisionFilterPair(a, self.door, la, 0, 0, physicsClientId=self.cid)
            for b in bodies[i + 1:]:
                for la in range(-1, 7):
                    for lb in range(-1, 7):
                        p.setCollisionFilterPair(a, b, la, lb, 0, physicsClientId=self.cid)
        self.cameras = {c.name: c for c in CAMERAS}
        self.base_xyz: dict[str, tuple[float, float, float]] = {
            a: m.base_xyz for a, m in self.mounts.items()}
        # Where items being moved will be put down (object centre), set by the executor for
        # its running tasks: other carries keep clear of these places too.
        self.reserved: dict[str, np.ndarray] = {}
        self.held: dict[str, int] = {}  # item -> its grasp constraint (simulator.grip.grasp)
        self.level: set[str] = set()    # held items kept upright (simulator.grip.hold_level)

    # -- building -----------------------------------------------------------------------
    def _box(self, half: tuple[float, float, float], pos: tuple[float, float, float],
             rgba=(0.75, 0.7, 0.6, 1.0), surface: str | None = None,
             name: str | None = None) -> int:
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.cid)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba,
                                  physicsClientId=self.cid)
        body = p.createMultiBody(0.0, col, vis, pos, physicsClientId=self.cid)
        self.furniture.append(body)
        self.part_names[body] = name or surface or f"furniture part {len(self.furniture)}"
        if surface is not None:
            rect = (pos[0] - half[0], pos[0] + half[0], pos[1] - half[1], pos[1] + half[1])
            self.surfaces[surface] = Surface(surface, pos[2] + half[2], rect)
            self.surface_body[surface] = body
        return body

    def _panel(self, x: tuple[float, float], y: tuple[float, float], z: tuple[float, float],
               **kw) -> int:
        half = ((x[1] - x[0]) / 2, (y[1] - y[0]) / 2, (z[1] - z[0]) / 2)
        return self._box(half, ((x[0] + x[1]) / 2, (y[0] + y[1]) / 2, (z[0] + z[1]) / 2), **kw)

    def _build_object(self, name: str, aside: int) -> int:
        """The item's body, in the box (the six) or the ``aside``-th spot on the floor."""
        spec = self.specs[name]
        if spec.shape == "box":
            half = tuple(s / 2 for s in spec.size)
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.cid)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=spec.rgba,
                                      physicsClientId=self.cid)
        else:
            r, h = spec.size
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=h,
                                         physicsClientId=self.cid)
            vis = p.createVisualShape(p.GEOM_CYLINDER, radius=r, length=h, rgbaColor=spec.rgba,
                                      physicsClientId=self.cid)
        if name in START_XY:
            x, y = START_XY[name]
            z = BOX_FLOOR + spec.height / 2 + 1e-3
        else:
            (x, y), z = EXTRA_XY, spec.height / 2 + 1e-3
            y += EXTRA_STEP * aside
        body = p.createMultiBody(spec.mass, col, vis, (x, y, z), physicsClientId=self.cid)
        p.changeDynamics(body, -1, lateralFriction=0.8, spinningFriction=0.001,
                         rollingFriction=0.001,
                         activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING,
                         physicsClientId=self.cid)
        return body

    def _build_robot(self, mount: AgentMount) -> None:
        path = urdf.write(mount.model.name, urdf.arm_urdf(mount.model))
        quat = p.getQuaternionFromEuler((0, 0, mount.base_yaw))
        body = p.loadURDF(path, mount.base_xyz, quat, useFixedBase=True,
                          physicsClientId=self.cid)
        # The base and column stand on their mount: skip those permanent contacts (they
        # cost a third of each step and carry no information).
        for link in (-1, 0):
            for other in self.furniture + [self.floor]:
                p.setCollisionFilterPair(body, other, link, -1, 0, physicsClientId=self.cid)
        self.robots[mount.agent] = body
        self.tools[mount.agent] = p.getNumJoints(body, physicsClientId=self.cid) - 1
        self._joints[mount.agent] = list(range(mount.model.dof))
        self._efforts[mount.agent] = [float(f) for f in mount.model.max_joint_effort]
        # The URDF's velocity limits bound pybullet's position motors (maxVelocity per joint).
        for j in range(mount.model.dof):
            p.changeDynamics(body, j, maxJointVelocity=float(mount.model.max_joint_velocity[j]),
                             physicsClientId=self.cid)
        if mount.mobile:
            sx, sy = CAPDI_BASE_SIZE
            h = mount.base_xyz[2]
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=(sx / 2, sy / 2, h / 2 - 0.01),
                                         physicsClientId=self.cid)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=(sx / 2, sy / 2, h / 2 - 0.01),
                                      rgbaColor=(0.3, 0.3, 0.35, 1), physicsClientId=self.cid)
            x, y, _ = mount.base_xyz
            self.capdi_base = p.createMultiBody(0.0, col, vis,
                                                (x, y - layout.CAPDI_ARM_OFFSET_Y, h / 2),
                                                physicsClientId=self.cid)
        # Arm links do not touch the items: the hand's cylinders stand in for a gripper that
        # closes around them, and the motions keep the rest of the arm above the items
        # (carried items still collide with everything else).
        for obj in self.objects.values():
            for link in range(-1, mount.model.dof + 1):
                p.setCollisionFilterPair(body, obj, link, -1, 0, physicsClientId=self.cid)
        self._rest[mount.agent] = self._home_pose(mount)
        q0 = self.rest_pose(mount.agent)
        for j, v in enumerate(q0):
            p.resetJointState(body, j, float(v), physicsClientId=self.cid)
        self.hold(mount.agent, q0)

    # -- state --------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the state right after building (objects in the box, door closed).

        ``restoreState`` alone does not bring back everything (activation/sleep states,
        motor targets), and two runs after it differed; a fresh physics client built in the
        same order (about 0.1 s) is bit-identical, so reset rebuilds. Nothing is removed
        body by body (``removeBody`` leaks)."""
        self.close()
        self.__init__(self.scenario, self.extra_objects)

    def close(self) -> None:
        if p.isConnected(self.cid):
            p.disconnect(self.cid)

    def step(self) -> None:
        grip.level_held(self, DT)
        p.stepSimulation(physicsClientId=self.cid)

    def _home_pose(self, mount: AgentMount) -> np.ndarray:
        """Hand pointing down 0.35 m above the base, 0.2 m towards the user (CAPDI: 0.5 m
        above, 0.25 m ahead): close to the arm's tasks, so moves from/to it sweep little."""
        from simulator import ik

        x, y, z = mount.base_xyz
        home = (x, y + 0.25, z + 0.5) if mount.mobile else (x, y - 0.2, z + 0.35)
        res = ik.solve(mount.model, mount.base_pose(), home, (0.0, 0.0, -1.0))
        if not res.ok:
            raise RuntimeError(f"{mount.agent}: no home pose at {home}")
        return res.q

    def rest_pose(self, agent: str) -> np.ndarray:
        """The agent's home configuration (hand down above its workspace)."""
        return self._rest[agent].copy()

    def arm_q(self, agent: str) -> np.ndarray:
        body = self.robots[agent]
        n = self.mounts[agent].model.dof
        return np.array([s[0] for s in p.getJointStates(body, range(n), physicsClientId=self.cid)])

    def set_arm(self, agent: str, q: np.ndarray) -> None:
        """Teleport the joints (used for reach checks, not during execution)."""
        for j, v in enumerate(q):
            p.resetJointState(self.robots[agent], j, float(v), physicsClientId=self.cid)

    def hold(self, agent: str, q: np.ndarray) -> None:
        """Position-control the joints towards ``q`` within the model's speed and effort."""
        model = self.mounts[agent].model
        n = model.dof
        p.setJointMotorControlArray(self.robots[agent], self._joints[agent], p.POSITION_CONTROL,
                                    targetPositions=[float(v) for v in q],
                                    forces=self._efforts[agent], positionGains=[0.6] * n,
                                    physicsClientId=self.cid)

    def drive_arm(self, agent: str, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Put the joints on their trajectory at this step (kinematic drive: the arm follows
        its time-parametrized, speed-limited trajectory exactly; items, the door and
        contacts stay dynamic), and hold it there with the motors."""
        body = self.robots[agent]
        for j, v in enumerate(q):
            p.resetJointState(body, j, float(v), 0.0 if qd is None else float(qd[j]),
                              physicsClientId=self.cid)
        self.hold(agent, q)

    def base_transform(self, agent: str) -> np.ndarray:
        return self.mounts[agent].base_pose(self.base_xyz[agent])

    def set_base(self, agent: str, xyz: tuple[float, float, float]) -> None:
        """Move a mobile agent's base (kinematic drive) with its arm."""
        mount = self.mounts[agent]
        if not mount.mobile:
            raise ValueError(f"agent {agent!r} has a fixed base")
        xyz = tuple(float(c) for c in xyz)
        self.base_xyz[agent] = xyz
        quat = p.getQuaternionFromEuler((0, 0, mount.base_yaw))
        p.resetBasePositionAndOrientation(self.robots[agent], xyz, quat, physicsClientId=self.cid)
        if self.capdi_base is not None:
            centre = (xyz[0], xyz[1] - layout.CAPDI_ARM_OFFSET_Y, xyz[2] / 2)
            p.resetBasePositionAndOrientation(self.capdi_base, centre,
                                              (0, 0, 0, 1), physicsClientId=self.cid)

    def tool_pose(self, agent: str) -> np.ndarray:
        s = p.getLinkState(self.robots[agent], self.tools[agent], computeForwardKinematics=True,
                           physicsClientId=self.cid)
        T = np.eye(4)
        T[:3, :3] = np.array(p.getMatrixFromQuaternion(s[5])).reshape(3, 3)
        T[:3, 3] = s[4]
        return T

    def in_collision(self, agent: str, margin: float = 0.0) -> bool:
        """Whether the agent's arm (past its base column) touches furniture or other robots."""
        body = self.robots[agent]
        others = self.furniture + [b for a, b in self.robots.items() if a != agent]
        if self.capdi_base is not None and agent not in self._mobile_agents():
            others.append(self.capdi_base)
        for other in others:
            for c in p.getClosestPoints(body, other, margin, physicsClientId=self.cid):
                if c[3] >= 1:  # link 0 is the base column standing on its mount
                    return True
        return False

    def _mobile_agents(self) -> list[str]:
        return [a for a, m in self.mounts.items() if m.mobile]

    # -- objects and surfaces -----------------------------------------------------------
    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        pos, orn = p.getBasePositionAndOrientation(self.objects[name], physicsClientId=self.cid)
        return np.array(pos), np.array(orn)

    def tilt_of(self, name: str) -> float:
        """Degrees between the object's vertical axis and the world's (0: standing upright)."""
        return math.degrees(grip.tilt(self.object_pose(name)[1]))

    def surface_of(self, name: str) -> str | None:
        """The support surface the object rests on, from contact points (or None).

        The object must touch the surface's body with contacts at the surface's height
        (within 1 cm) and inside its rectangle.
        """
        body = self.objects[name]
        for sname, surf in self.surfaces.items():
            pts = p.getContactPoints(body, self.surface_body[sname], physicsClientId=self.cid)
            x0, x1, y0, y1 = surf.rect
            for c in pts:
                x, y, z = c[6]
                if abs(z - surf.z) < 0.01 and x0 <= x <= x1 and y0 <= y <= y1:
                    return sname
        return None

    # -- fridge door and tap ----------------------------------------------------------------
    def set_door_target(self, angle: float) -> None:
        p.setJointMotorControl2(self.door, 0, p.POSITION_CONTROL, targetPosition=float(angle),
                                force=DOOR_MAX_FORCE, maxVelocity=DOOR_MAX_VELOCITY,
                                positionGain=0.5,
                                physicsClientId=self.cid)

    def set_door_angle(self, angle: float) -> None:
        """Teleport the door (reach checks only); execution uses :meth:`set_door_target`."""
        p.resetJointState(self.door, 0, float(angle), physicsClientId=self.cid)

    def door_angle(self) -> float:
        return float(p.getJointState(self.door, 0, physicsClientId=self.cid)[0])

    def door_velocity(self) -> float:
        return float(p.getJointState(self.door, 0, physicsClientId=self.cid)[1])

    def set_tap(self, on: bool) -> None:
        self.tap_on = bool(on)

    # -- cameras ------------------------------------------------------------------------
    def depth_image(self, camera: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Metric depth (H, W) in metres along the optical axis, and the 4x4 view and
        projection matrices (OpenGL convention, column-major as pybullet returns them,
        reshaped row-major here: ``view @ [x, y, z, 1]`` gives camera coordinates)."""
        try:
            cam = self.cameras[camera]
        except KeyError:
            raise ValueError(f"unknown camera {camera!r}; known: {sorted(self.cameras)}") from None
        view = p.computeViewMatrix(cam.eye, cam.target, (0, 0, 1), physicsClientId=self.cid)
        proj = p.computeProjectionMatrixFOV(cam.fov_deg, cam.width / cam.height, cam.near,
                                            cam.far, physicsClientId=self.cid)
        _, _, _, buf, _ = p.getCameraImage(cam.width, cam.height, view, proj,
                                           renderer=p.ER_TINY_RENDERER,
                                           physicsClientId=self.cid)
        zbuf = np.asarray(buf, dtype=float).reshape(cam.height, cam.width)
        depth = cam.far * cam.near / (cam.far - (cam.far - cam.near) * zbuf)
        return (depth, np.asarray(view).reshape(4, 4).T, np.asarray(proj).reshape(4, 4).T)

