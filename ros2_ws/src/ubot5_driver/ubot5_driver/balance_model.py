"""The uBot-5 as a wheeled inverted pendulum, derived from the robot description (URDF).

The body is everything but the two wheels: base, trunk and both arms in their current
posture. Pinocchio sums the bodies' spatial inertias in the base_link frame (the axle), which
gives the body's mass, centre of mass and pitch and yaw inertias for the posture; the wheels
give their mass and spin inertia. With x the axle's forward travel [m], d the body pitch
[rad] measured from the upright equilibrium (the centre of mass straight above the axle) and
tau the sum of both wheel motors' torques [N m] (on the wheels; the body feels -tau), the
Lagrangian linearised at the equilibrium is

    [M + m_w + J_w / r^2   M l        ] [x'']   [ tau / r      ]
    [M l                   I_b + M l^2] [d''] = [ M g l d - tau]

with M, l, I_b the body's mass, centre-of-mass distance from the axle and pitch inertia about
its centre of mass, m_w and J_w the wheels' total mass and spin inertia and r their radius.
A held object (`Payload`: its sensed mass as a point at the hands, in base_link) is part
of the body: it moves the centre of mass (and so the equilibrium) and adds to the inertias.
Yaw (rate w [rad/s]) obeys I_yaw w' = (tau_right - tau_left) s / (2 r) with s the wheel
separation. Pitch is positive leaning forward (REP 103: rotation about +y).

ROS-free; SI units.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

GRAVITY_M_S2 = 9.81
WHEEL_JOINTS = ("left_wheel_joint", "right_wheel_joint")


class BalanceModelError(ValueError):
    """A description the model cannot use, or a bad posture (unknown joint, NaN)."""


@dataclass(frozen=True)
class Payload:
    """A held object as a point mass: mass [kg] at `position_base_m` (base_link, the axle)
    [m], e.g. the weight the hands carry over the point between them."""

    mass_kg: float
    position_base_m: tuple[float, float, float]

    def __post_init__(self):
        position = np.asarray(self.position_base_m, dtype=float)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise BalanceModelError("payload position: 3 finite values [m] needed")
        if not (math.isfinite(self.mass_kg) and self.mass_kg >= 0.0):
            raise BalanceModelError(f"payload mass must be finite and >= 0, got {self.mass_kg}")


@dataclass(frozen=True)
class PendulumParameters:
    """The wheeled inverted pendulum of one posture."""

    body_mass_kg: float
    body_com_base_m: np.ndarray  # body centre of mass in base_link (the axle) [m]
    body_pitch_inertia_kg_m2: float  # about the body's centre of mass, y axis
    yaw_inertia_kg_m2: float  # whole robot about the vertical through the axle centre
    wheel_mass_kg: float  # both wheels
    wheel_spin_inertia_kg_m2: float  # both wheels, about the axle
    wheel_radius_m: float
    wheel_separation_m: float

    @property
    def com_distance_m(self) -> float:
        """Distance l from the axle to the body's centre of mass in the pitch plane [m]."""
        return math.hypot(self.body_com_base_m[0], self.body_com_base_m[2])

    @property
    def equilibrium_pitch_rad(self) -> float:
        """Body pitch [rad] that puts the centre of mass straight above the axle."""
        return -math.atan2(self.body_com_base_m[0], self.body_com_base_m[2])

    def mass_matrix(self, lean_rad: float = 0.0) -> np.ndarray:
        """The pendulum's mass matrix on [x, d] at a lean from the upright [rad] (the
        coupling M l cos d; 0: the linearisation)."""
        m, lever, r = self.body_mass_kg, self.com_distance_m, self.wheel_radius_m
        coupling = m * lever * math.cos(lean_rad)
        return np.array([[m + self.wheel_mass_kg + self.wheel_spin_inertia_kg_m2 / r**2,
                          coupling],
                         [coupling, self.body_pitch_inertia_kg_m2 + m * lever**2]])

    def pitch_dynamics(self, wheel_viscous_nm_s_per_rad: float = 0.0
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (A, B): state [x, d, x', d'] ([m], [rad], [m/s], [rad/s]), input the
        total wheel torque [N m]. Viscous wheel friction (both wheels together, on the
        wheel-to-body velocity x'/r - d') is optional."""
        m, lever, r = self.body_mass_kg, self.com_distance_m, self.wheel_radius_m
        inverse = np.linalg.inv(self.mass_matrix())
        b = wheel_viscous_nm_s_per_rad
        # Generalised forces: [tau / r, M g l d - tau] with the friction torque -b (x'/r - d').
        stiffness = np.array([[0.0, 0.0], [0.0, m * GRAVITY_M_S2 * lever]])
        damping = -b * np.array([[1 / r**2, -1 / r], [-1 / r, 1.0]])
        torque = np.array([1 / r, -1.0])
        a = np.zeros((4, 4))
        a[0:2, 2:4] = np.eye(2)
        a[2:4, 0:2] = inverse @ stiffness
        a[2:4, 2:4] = inverse @ damping
        bmat = np.zeros((4, 1))
        bmat[2:4, 0] = inverse @ torque
        return a, bmat

    def yaw_dynamics(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (A, B): state [yaw, yaw rate], input tau_right - tau_left [N m]."""
        gain = self.wheel_separation_m / (2 * self.wheel_radius_m) / self.yaw_inertia_kg_m2
        return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [gain]])


class BalanceModel:
    """Pinocchio model of the whole robot; `parameters(posture)` for any trunk/arm posture."""

    def __init__(self, urdf: Path | str | None = None):
        if urdf is None:
            from ubot5_description.paths import urdf_path

            urdf = urdf_path()
        self.model = pin.buildModelFromUrdf(str(urdf))
        self.data = self.model.createData()
        try:
            self._wheel_ids = [self.model.getJointId(n) for n in WHEEL_JOINTS]
            if any(j >= self.model.njoints for j in self._wheel_ids):
                raise KeyError
        except KeyError as exc:
            raise BalanceModelError(f"{urdf}: no {' / '.join(WHEEL_JOINTS)}") from exc
        placements = [self.model.jointPlacements[j] for j in self._wheel_ids]
        if any(abs(p.translation[0]) > 1e-9 or abs(p.translation[2]) > 1e-9 for p in placements):
            raise BalanceModelError("the wheel axes must pass through base_link's origin")
        self.wheel_separation_m = float(abs(placements[0].translation[1]
                                            - placements[1].translation[1]))
        self.wheel_radius_m = _wheel_radius(urdf)
        wheels = [self.model.inertias[j] for j in self._wheel_ids]
        self.wheel_mass_kg = float(sum(w.mass for w in wheels))
        axis = self.model.joints[self._wheel_ids[0]].extract().shortname()
        if not axis.endswith("Y") and "Unaligned" not in axis:
            raise BalanceModelError(f"wheel joints must turn about y, got {axis}")
        self.wheel_spin_inertia_kg_m2 = float(sum(w.inertia[1, 1] for w in wheels))
        self.joint_names = tuple(self.model.names[j] for j in range(1, self.model.njoints))

    def parameters(self, positions_rad: Mapping[str, float] | None = None,
                   payload: Payload | None = None) -> PendulumParameters:
        """The pendulum for a posture: joint name -> angle [rad] (others at 0; wheels ignored),
        with a held `payload` as part of the body."""
        q = pin.neutral(self.model)
        for name, value in (positions_rad or {}).items():
            if name in WHEEL_JOINTS:
                continue
            if not self.model.existJointName(name):
                raise BalanceModelError(f"unknown joint '{name}'")
            if not math.isfinite(value):
                raise BalanceModelError(f"{name}: NaN/Inf rejected")
            joint = self.model.joints[self.model.getJointId(name)]
            if joint.nq != 1:
                raise BalanceModelError(f"{name}: nq {joint.nq} not supported")
            q[joint.idx_q] = value
        pin.forwardKinematics(self.model, self.data, q)
        body = pin.Inertia.Zero()
        whole = pin.Inertia.Zero()
        for j in range(self.model.njoints):
            inertia = self.data.oMi[j].act(self.model.inertias[j])
            whole += inertia
            if j not in self._wheel_ids:
                body += inertia
        if payload is not None and payload.mass_kg > 0.0:
            point = pin.Inertia(float(payload.mass_kg),
                                np.asarray(payload.position_base_m, dtype=float), np.zeros((3, 3)))
            body += point
            whole += point
        com = np.array(body.lever)
        # Yaw: the whole robot's inertia about the vertical through the axle centre, plus the
        # wheels' spin seen from the turning body (each turns at w s / (2 r)).
        yaw = whole.matrix()[5, 5]
        yaw += self.wheel_spin_inertia_kg_m2 * (self.wheel_separation_m
                                                / (2 * self.wheel_radius_m)) ** 2
        return PendulumParameters(
            body_mass_kg=float(body.mass), body_com_base_m=com,
            body_pitch_inertia_kg_m2=float(body.inertia[1, 1]), yaw_inertia_kg_m2=float(yaw),
            wheel_mass_kg=self.wheel_mass_kg,
            wheel_spin_inertia_kg_m2=self.wheel_spin_inertia_kg_m2,
            wheel_radius_m=self.wheel_radius_m, wheel_separation_m=self.wheel_separation_m)


def _wheel_radius(urdf) -> float:
    import xml.etree.ElementTree as ET

    for link in ET.parse(str(urdf)).getroot().iter("link"):
        if link.get("name") == "left_wheel_link":
            cylinder = link.find("collision/geometry/cylinder")
            if cylinder is not None:
                return float(cylinder.get("radius"))
    raise BalanceModelError(f"{urdf}: no left_wheel_link collision cylinder")
