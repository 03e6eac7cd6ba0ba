"""The PyBullet side of the simulator: the robot body, the floor and spawned objects.

Only this module talks to PyBullet. Arrays are in the order of `actuated_joint_names`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet
import pybullet_data

END_EFFECTOR_LINKS = {"left": "left_end_effector", "right": "right_end_effector"}
CASTER_LINKS = ("front_caster_link", "rear_caster_link")
STAND_CLEARANCE_M = 0.01  # wheels this far above the floor when held in the stand
BUCKET_PEDESTAL_MARGIN_M = 0.02  # a raised bucket's pedestal is this much wider (radius)
PEDESTAL_FRICTION = 1.0
# The casters' suspension: a sprung, damped floor contact [N/m], [N s/m]. With the casters
# 0.07 m from the axle the base pitches by ~1 degree when the wheel motors accelerate it at
# full current, and the pitch mode is about critically damped.
CASTER_CONTACT_STIFFNESS_N_M = 120000.0
CASTER_CONTACT_DAMPING_N_S_M = 6000.0
MODES = ("stand", "drive", "balance")


class WorldError(ValueError):
    """A request the world cannot carry out (unknown arm, bad geometry, ...)."""


@dataclass(frozen=True)
class WallSegment:
    """A straight wall from (x0, y0) to (x1, y1) in the world frame [m]."""

    x0: float
    y0: float
    x1: float
    y1: float


class PyBulletWorld:
    """A headless PyBullet world holding one uBot-5.

    `mode` "stand": the base is held fixed (the thesis's grasp experiments), wheels free.
    "drive": the base is free on its wheels on the floor; the skid spheres (casters) in front of
    and behind the axle touch the floor too, so it cannot pitch over. "balance": the base free
    on its two wheels; the casters touch the floor only until `retract_casters()`.
    """

    def __init__(self, urdf_path: Path, time_step_s: float, mode: str = "stand"):
        if mode not in MODES:
            raise WorldError(f"unknown simulator mode '{mode}' (available: {', '.join(MODES)})")
        self.time_step_s = time_step_s
        self.mode = mode
        self._client = pybullet.connect(pybullet.DIRECT)
        self._p = _ClientBound(self._client)
        self._urdf_path = Path(urdf_path)
        self._objects: dict[str, list[int]] = {}
        self._object_counter = 0
        self._build()

    def _build(self) -> None:
        p = self._p
        p.resetSimulation()
        p.setGravity(0.0, 0.0, -9.81)
        p.setPhysicsEngineParameter(fixedTimeStep=self.time_step_s, numSubSteps=0,
                                    numSolverIterations=20, solverResidualThreshold=0.0,
                                    deterministicOverlappingPairs=1)
        p.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.floor_id = p.loadURDF("plane.urdf")
        wheel_radius = self._wheel_radius_from_urdf()
        fixed = self.mode == "stand"
        self.base_height_m = wheel_radius + (STAND_CLEARANCE_M if fixed else 0.0)
        self.robot_id = p.loadURDF(str(self._urdf_path),
                                   basePosition=(0.0, 0.0, self.base_height_m),
                                   useFixedBase=fixed,
                                   flags=pybullet.URDF_USE_INERTIA_FROM_FILE
                                   | pybullet.URDF_USE_IMPLICIT_CYLINDER)
        self._index_joints()
        self.casters_down = True
        # PyBullet's base pose is the base link's centre of mass; base_link lies below it.
        inertial_position, inertial_orientation = p.getDynamicsInfo(self.robot_id, -1)[3:5]
        if np.max(np.abs(np.array(inertial_orientation) - (0.0, 0.0, 0.0, 1.0))) > 1e-9:
            raise WorldError("base_link's inertial frame must not be rotated")
        self._base_com_offset_m = np.array(inertial_position)
        # Disable PyBullet's default velocity motors; friction motors are set every step.
        p.setJointMotorControlArray(self.robot_id, self.joint_indices, pybullet.VELOCITY_CONTROL,
                                    targetVelocities=[0.0] * self.num_joints,
                                    forces=[0.0] * self.num_joints)
        for link in range(-1, p.getNumJoints(self.robot_id)):
            p.changeDynamics(self.robot_id, link, linearDamping=0.0, angularDamping=0.0,
                             jointDamping=0.0)
        for name in CASTER_LINKS:
            p.changeDynamics(self.robot_id, self.link_index[name],
                             contactStiffness=CASTER_CONTACT_STIFFNESS_N_M,
                             contactDamping=CASTER_CONTACT_DAMPING_N_S_M)
        self._objects.clear()

    def _wheel_radius_from_urdf(self) -> float:
        import xml.etree.ElementTree as ET

        root = ET.parse(self._urdf_path).getroot()
        for link in root.iter("link"):
            if link.get("name") == "left_wheel_link":
                cylinder = link.find("collision/geometry/cylinder")
                if cylinder is not None:
                    return float(cylinder.get("radius"))
        raise WorldError(f"{self._urdf_path}: no left_wheel_link cylinder")

    def _index_joints(self) -> None:
        p = self._p
        names, indices, lower, upper, max_velocity = [], [], [], [], []
        self.link_index: dict[str, int] = {}
        for j in range(p.getNumJoints(self.robot_id)):
            info = p.getJointInfo(self.robot_id, j)
            self.link_index[info[12].decode()] = j
            if info[2] != pybullet.JOINT_REVOLUTE:
                continue
            names.append(info[1].decode())
            indices.append(j)
            lo, hi = info[8], info[9]
            if hi <= lo:  # continuous joint
                lo, hi = -math.inf, math.inf
            lower.append(lo)
            upper.append(hi)
            max_velocity.append(info[11])
        self.actuated_joint_names = tuple(names)
        self.joint_indices = indices
        self.num_joints = len(indices)
        self.lower_limits_rad = np.array(lower)
        self.upper_limits_rad = np.array(upper)
        self.max_velocity_rad_s = np.array(max_velocity)
        self._zero_velocities = [0.0] * self.num_joints

    def set_link_contact(self, link_name: str, stiffness_n_per_m: float,
                         damping_n_s_per_m: float) -> None:
        """A link's contacts become a spring [N/m] and damper [N s/m] (PyBullet's soft contact;
        in series with the other body's, which is rigid for walls, buckets and the floor).
        Friction is left as it is."""
        if link_name not in self.link_index:
            raise WorldError(f"no link '{link_name}'")
        if not (math.isfinite(stiffness_n_per_m) and stiffness_n_per_m > 0
                and math.isfinite(damping_n_s_per_m) and damping_n_s_per_m >= 0):
            raise WorldError("contact stiffness must be finite and > 0, damping finite and >= 0")
        self._p.changeDynamics(self.robot_id, self.link_index[link_name],
                               contactStiffness=float(stiffness_n_per_m),
                               contactDamping=float(damping_n_s_per_m))

    def link_contact(self, link_name: str) -> tuple[float, float]:
        """PyBullet's contact stiffness [N/m] and damping [N s/m] of a link (-1, -1: rigid)."""
        info = self._p.getDynamicsInfo(self.robot_id, self.link_index[link_name])
        return float(info[9]), float(info[8])

    def link_friction(self, link_name: str) -> float:
        """PyBullet's lateral friction coefficient of a link."""
        return float(self._p.getDynamicsInfo(self.robot_id, self.link_index[link_name])[1])

    def link_sphere_radius_m(self, link_name: str) -> float:
        """Radius of a link's sphere collision shape [m]."""
        shapes = self._p.getCollisionShapeData(self.robot_id, self.link_index[link_name])
        spheres = [s for s in shapes if s[2] == pybullet.GEOM_SPHERE]
        if not spheres:
            raise WorldError(f"link '{link_name}' has no sphere collision shape")
        return float(spheres[0][3][0])

    def retract_casters(self) -> None:
        """Balance mode: the casters stop touching anything (the robot balances on its wheels)."""
        if self.mode != "balance":
            raise WorldError(f"casters retract only in balance mode (mode is {self.mode})")
        for name in CASTER_LINKS:
            self._p.setCollisionFilterGroupMask(self.robot_id, self.link_index[name], 0, 0)
        self.casters_down = False

    def reset(self) -> None:
        """Rebuild the world: robot at the zero posture, objects removed."""
        self._build()

    def set_joint_positions(self, positions_rad: np.ndarray) -> None:
        for j, q in zip(self.joint_indices, positions_rad):
            self._p.resetJointState(self.robot_id, j, float(q), 0.0)

    def read_joints(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions [rad] and velocities [rad/s]."""
        states = self._p.getJointStates(self.robot_id, self.joint_indices)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def apply_joint_torques(self, torques_nm: np.ndarray, friction_limits_nm: np.ndarray) -> None:
        """Motor torques for the next step, and the static/kinetic friction each joint can give."""
        p = self._p
        p.setJointMotorControlArray(self.robot_id, self.joint_indices, pybullet.VELOCITY_CONTROL,
                                    targetVelocities=self._zero_velocities,
                                    forces=friction_limits_nm.tolist())
        p.setJointMotorControlArray(self.robot_id, self.joint_indices, pybullet.TORQUE_CONTROL,
                                    forces=torques_nm.tolist())

    def apply_link_force(self, link_name: str, force_world_n: np.ndarray) -> None:
        """An external force at a link's frame origin for the next step, world frame [N]."""
        link = self.link_index[link_name]
        position = self._p.getLinkState(self.robot_id, link)[4]
        self._p.applyExternalForce(self.robot_id, link, force_world_n.tolist(), position,
                                   pybullet.WORLD_FRAME)

    def step(self) -> None:
        self._p.stepSimulation()

    def link_pose(self, link_name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position [m] and orientation (x, y, z, w) of a link frame."""
        state = self._p.getLinkState(self.robot_id, self.link_index[link_name],
                                     computeForwardKinematics=True)
        return np.array(state[4]), np.array(state[5])

    def link_velocity(self, link_name: str) -> np.ndarray:
        """World linear velocity [m/s] of a link frame (its centre of mass)."""
        if link_name not in self.link_index:
            raise WorldError(f"no link '{link_name}'")
        state = self._p.getLinkState(self.robot_id, self.link_index[link_name],
                                     computeLinkVelocity=True)
        return np.array(state[6])

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World position [m] and orientation (x, y, z, w) of the base_link frame (the axle)."""
        com_position, orientation = self._p.getBasePositionAndOrientation(self.robot_id)
        rotation = np.array(self._p.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        return np.array(com_position) - rotation @ self._base_com_offset_m, np.array(orientation)

    def link_position_in_base(self, link_name: str) -> np.ndarray:
        """A link frame's position in base_link [m] (for links fixed to the base)."""
        if link_name not in self.link_index:
            raise WorldError(f"no link '{link_name}'")
        position, _ = self.link_pose(link_name)
        base_position, _ = self.base_pose()
        return self.rotation_world_from_base().T @ (position - base_position)

    def base_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear [m/s] and angular [rad/s] velocity of the base_link frame, world axes."""
        com_linear, angular = (np.array(v) for v in self._p.getBaseVelocity(self.robot_id))
        offset_world = self.rotation_world_from_base() @ self._base_com_offset_m
        return com_linear - _cross(angular, offset_world), angular

    def rotation_world_from_base(self) -> np.ndarray:
        _, orientation = self._p.getBasePositionAndOrientation(self.robot_id)
        return np.array(self._p.getMatrixFromQuaternion(orientation)).reshape(3, 3)

    # Objects --------------------------------------------------------------------------------
    def _new_name(self, kind: str) -> str:
        self._object_counter += 1
        return f"{kind}_{self._object_counter}"

    def spawn_walls(self, segments: list[WallSegment], thickness_m: float,
                    height_m: float) -> list[str]:
        if thickness_m <= 0 or height_m <= 0:
            raise WorldError("wall thickness and height must be positive")
        names = []
        for seg in segments:
            length = math.hypot(seg.x1 - seg.x0, seg.y1 - seg.y0)
            if not math.isfinite(length) or length <= 0:
                raise WorldError(f"degenerate wall segment {seg}")
            half = (length / 2 + thickness_m / 2, thickness_m / 2, height_m / 2)
            shape = self._p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
            visual = self._p.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                               rgbaColor=(0.55, 0.45, 0.35, 1))
            yaw = math.atan2(seg.y1 - seg.y0, seg.x1 - seg.x0)
            body = self._p.createMultiBody(
                baseMass=0.0, baseCollisionShapeIndex=shape, baseVisualShapeIndex=visual,
                basePosition=((seg.x0 + seg.x1) / 2, (seg.y0 + seg.y1) / 2, height_m / 2),
                baseOrientation=self._p.getQuaternionFromEuler((0.0, 0.0, yaw)))
            name = self._new_name("wall")
            self._objects[name] = [body]
            names.append(name)
        return names

    def spawn_bucket(self, diameter_m: float, height_m: float, mass_kg: float,
                     lateral_friction: float, position_m: np.ndarray) -> str:
        """A solid cylinder standing with its base centre at `position_m` (world) [m].

        Above the floor (z > 0) it stands on a fixed round pedestal reaching up to its base,
        `BUCKET_PEDESTAL_MARGIN_M` wider than the bucket, friction `PEDESTAL_FRICTION` (PyBullet
        multiplies the two bodies' coefficients, so the bucket's own coefficient is the one
        that counts against the pedestal and against the rubber end-effectors (1.0)).
        """
        position = np.asarray(position_m, dtype=float)
        values = (diameter_m, height_m, mass_kg, lateral_friction)
        if not (np.isfinite(values).all() and np.isfinite(position).all()
                and position.shape == (3,)):
            raise WorldError("bucket geometry, mass, friction and position must be finite")
        if min(values) <= 0:
            raise WorldError("bucket diameter, height, mass and friction must be positive")
        if position[2] < 0:
            raise WorldError("the bucket's base must not be below the floor")
        radius = diameter_m / 2
        p = self._p
        shape = p.createCollisionShape(pybullet.GEOM_CYLINDER, radius=radius, height=height_m)
        visual = p.createVisualShape(pybullet.GEOM_CYLINDER, radius=radius, length=height_m,
                                     rgbaColor=(0.2, 0.4, 0.8, 1))
        body = p.createMultiBody(
            baseMass=mass_kg, baseCollisionShapeIndex=shape, baseVisualShapeIndex=visual,
            basePosition=(float(position[0]), float(position[1]),
                          float(position[2]) + height_m / 2))
        p.changeDynamics(body, -1, lateralFriction=lateral_friction)
        bodies = [body]
        if position[2] > 1e-6:
            pedestal_radius = radius + BUCKET_PEDESTAL_MARGIN_M
            shape = p.createCollisionShape(pybullet.GEOM_CYLINDER, radius=pedestal_radius,
                                           height=float(position[2]))
            visual = p.createVisualShape(pybullet.GEOM_CYLINDER, radius=pedestal_radius,
                                         length=float(position[2]),
                                         rgbaColor=(0.5, 0.5, 0.5, 1))
            pedestal = p.createMultiBody(
                baseMass=0.0, baseCollisionShapeIndex=shape, baseVisualShapeIndex=visual,
                basePosition=(float(position[0]), float(position[1]), float(position[2]) / 2))
            p.changeDynamics(pedestal, -1, lateralFriction=PEDESTAL_FRICTION)
            bodies.append(pedestal)
        name = self._new_name("bucket")
        self._objects[name] = bodies
        return name

    def remove_objects(self, names: list[str] | None = None) -> int:
        targets = list(self._objects) if not names else names
        unknown = [n for n in targets if n not in self._objects]
        if unknown:
            raise WorldError(f"unknown objects {unknown} (spawned: {sorted(self._objects)})")
        for name in targets:
            for body in self._objects.pop(name):
                self._p.removeBody(body)
        return len(targets)

    def object_names(self) -> list[str]:
        return sorted(self._objects)

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position of the body's centre of mass [m] and orientation (x, y, z, w)."""
        if name not in self._objects:
            raise WorldError(f"unknown object '{name}' (spawned: {sorted(self._objects)})")
        body = self._objects[name][0]
        position, orientation = self._p.getBasePositionAndOrientation(body)
        return np.array(position), np.array(orientation)

    def contacts_with_robot(self, include_floor: bool = False
                            ) -> list[tuple[str, np.ndarray, np.ndarray, float]]:
        """Contacts of other bodies (spawned objects; the floor too if `include_floor`) with
        the robot.

        Each: (robot link name, position on the robot [m], normal into the robot, force [N]).
        """
        names = {index: name for name, index in self.link_index.items()}
        names[-1] = "base_link"
        out = []
        for c in self._p.getContactPoints(bodyA=self.robot_id):
            if c[2] == self.robot_id or (c[2] == self.floor_id and not include_floor):
                continue
            out.append((names.get(c[3], str(c[3])), np.array(c[5]), np.array(c[7]), c[9]))
        return out

    def close(self) -> None:
        if self._client is not None and pybullet.isConnected(self._client):
            pybullet.disconnect(self._client)
        self._client = None


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (np.cross costs ~50 us a call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


class _ClientBound:
    """pybullet functions with this world's physicsClientId filled in."""

    def __init__(self, client: int):
        self._client = client

    def __getattr__(self, name):
        bound = functools.partial(getattr(pybullet, name), physicsClientId=self._client)
        setattr(self, name, bound)
        return bound
