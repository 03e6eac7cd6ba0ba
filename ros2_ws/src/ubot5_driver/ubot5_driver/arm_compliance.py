"""Compliant end-effector and endpoint position control of one uBot-5 arm, ROS-free.

`ArmComplianceController` owns one arm's Pinocchio model (`ubot5_force.arm_model.ArmModel`),
its motor model (eq. 2.1 / 2.2 with calibrated gains), a thermal model and the controller
state, like pink's `Configuration`. Call `update()` once per control cycle (500 Hz) with the
arm's encoder positions, velocities and measured currents; it returns an `ArmCommand`:
motor currents (compliant mode) or joint position references (hold, endpoint mode).

Modes (thesis 5.2.2 and Appendix B)
- "hold": joint position hold by the motor servo.
- "compliant": virtual springs at the end-effector, tau = tau_gravity(q) + J^T (f_spring +
  f_profile), sent as currents. Gravity torques from the model at the present posture
  (`gravity_source="model"`) or, as in the thesis, held constant at the torques sensed from
  the motor currents when compliance switched on (`"sensed"`).
- "endpoint": endpoint position control: pseudo-inverse Jacobian steps at a set speed with a
  null-space posture term, added to joint position references.

Switching is bumpless: a mode starts from the current the previous one drew and blends to its
own over `blend_s`; position references are offset by I / kp (the servo's position gain) so
the servo starts with the current the arm already drew. A watchdog holds the arm while the
inputs are older than `watchdog_timeout_s` and resumes the requested mode when they return.

Torque -> current. The gearhead passes eta of the motor torque when the motor drives the load
and needs only eta of the load torque when the load back-drives it (eq. 2.1 / 2.2). Per joint
the controller picks the case from the motion: the measured velocity when the joint moves,
else the direction the spring torque pushes it (where it would start to move), blended
smoothly over `direction_torque_nm` around zero spring torque.

Currents are limited to min(current_limit_fraction x continuous rating, thermal allowance).
Frames: base_link axes (REP 103). Units: [m], [N], [N m], [rad], [A], [s].
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from ubot5_description.actuators import ActuatorTable, load_actuator_table

from ubot5_driver.endpoint_controller import (
    EndpointTargetError,
    Workspace,
    endpoint_step_rad,
)
from ubot5_driver.force_profile import ForceProfile
from ubot5_driver.motor_model import MotorModel
from ubot5_driver.moving_point import MovingPoint
from ubot5_driver.thermal_model import ThermalModel
from ubot5_driver.virtual_spring import SpringGains, spring_force_n

MODES = ("hold", "compliant", "endpoint")
GRAVITY_SOURCES = ("model", "sensed")
ARM_JOINTS = ("tilt", "pan", "twist", "elbow")
SENSED_TORQUE_TIME_CONSTANT_S = 0.05  # low-pass of the sensed torques (the "sensed" gravity)

__all__ = [
    "ARM_JOINTS", "GRAVITY_SOURCES", "MODES", "ArmCommand", "ArmComplianceController",
    "ComplianceConfig", "ComplianceError", "EndpointTargetError",
]


class ComplianceError(ValueError):
    """Bad configuration or input: unknown mode, wrong lengths, NaN/Inf, no profile mode."""


def _finite_positive(value, what: str, allow_zero: bool = False) -> float:
    number = float(value)
    ok = math.isfinite(number) and (number >= 0 if allow_zero else number > 0)
    if not ok:
        raise ComplianceError(f"{what} must be finite and {'>=' if allow_zero else '>'} 0, "
                              f"got {value!r}")
    return number


@dataclass(frozen=True)
class ComplianceConfig:
    """Controller settings (the node's parameters). Units in the names."""

    springs: SpringGains = field(default_factory=SpringGains)
    gravity_source: str = "model"
    equilibrium_speed_m_s: float = 0.10
    endpoint_speed_m_s: float = 0.10
    # Endpoint mode: near the target the step is distance * dt / endpoint_time_constant_s.
    endpoint_time_constant_s: float = 0.10
    null_space_gain_per_s: float = 2.0
    # Null-space posture (tilt, pan, twist, elbow) [rad]; None: the posture at mode entry.
    posture_rad: tuple | None = None
    jacobian_damping_m: float = 0.005
    target_tolerance_m: float = 0.005
    blend_s: float = 0.10
    watchdog_timeout_s: float = 0.05
    current_limit_fraction: float = 1.0
    # The motor servo's position gains (tilt, pan, twist, elbow) [A/rad] (servo_gains.yaml).
    hold_stiffness_a_per_rad: tuple = (120.0, 150.0, 80.0, 120.0)
    # Friction compensation: at rest this fraction of the calibrated static friction in the
    # direction the spring torque pushes, while moving `coulomb_compensation_fraction` of it
    # in the direction of motion (keep it below the kinetic/static ratio: no negative
    # friction).
    friction_compensation_fraction: float = 0.9
    coulomb_compensation_fraction: float = 0.6
    # A joint moves above this speed [rad/s]; one that stopped less than `motion_memory_s`
    # ago is taken to go on the way it moved [s].
    moving_velocity_rad_s: float = 0.003
    motion_memory_s: float = 0.2
    direction_torque_nm: float = 0.05
    # Yield bias: at rest, the joints' friction compensation also leans as if the spring
    # pushed `yield_bias_n` [N] along `yield_direction_base` (a unit vector in base axes,
    # the way the end-effector should give way, e.g. (-1, 0, 0) for a bumper meeting walls
    # ahead), so an expected contact meets the joints' static friction already mostly
    # compensated instead of pushed against it. The force itself is not applied: below the
    # static friction the arm stays put. 0 = off.
    yield_direction_base: tuple = (-1.0, 0.0, 0.0)
    yield_bias_n: float = 0.0
    # Compliant mode: a joint spring toward the posture (`posture_rad`, else the posture at
    # mode entry) projected into the Jacobian's null space [N m/rad] (no end-effector force:
    # the springs and the contact sensing are unchanged). A 4-joint arm under a 3-D spring
    # otherwise leaves its null space (the elbow's swing about the shoulder-wrist line) to
    # friction when the equilibrium moves. 0 = off.
    null_space_stiffness_nm_per_rad: float = 0.0
    workspace_margin_m: float = 0.01
    min_reach_m: float = 0.08
    floor_z_m: float = -0.10
    end_effector_radius_m: float = 0.04

    def __post_init__(self):
        if not isinstance(self.springs, SpringGains):
            raise ComplianceError("springs must be a SpringGains")
        if self.gravity_source not in GRAVITY_SOURCES:
            raise ComplianceError(f"gravity_source must be one of {GRAVITY_SOURCES}, got "
                                  f"{self.gravity_source!r}")
        for name in ("equilibrium_speed_m_s", "endpoint_speed_m_s", "endpoint_time_constant_s",
                     "target_tolerance_m", "watchdog_timeout_s", "current_limit_fraction",
                     "moving_velocity_rad_s", "direction_torque_nm"):
            _finite_positive(getattr(self, name), name)
        for name in ("null_space_gain_per_s", "jacobian_damping_m", "blend_s",
                     "friction_compensation_fraction", "coulomb_compensation_fraction",
                     "motion_memory_s", "workspace_margin_m", "min_reach_m",
                     "end_effector_radius_m", "yield_bias_n",
                     "null_space_stiffness_nm_per_rad"):
            _finite_positive(getattr(self, name), name, allow_zero=True)
        direction = np.asarray(self.yield_direction_base, dtype=float)
        if direction.shape != (3,) or not np.isfinite(direction).all() or not (
                abs(np.linalg.norm(direction) - 1.0) < 1e-6):
            raise ComplianceError("yield_direction_base must be a unit vector (3 values)")
        if not math.isfinite(self.floor_z_m):
            raise ComplianceError("floor_z_m must be finite")
        if len(self.hold_stiffness_a_per_rad) != 4:
            raise ComplianceError("hold_stiffness_a_per_rad needs 4 values")
        for value in self.hold_stiffness_a_per_rad:
            _finite_positive(value, "hold_stiffness_a_per_rad")
        if self.posture_rad is not None:
            posture = np.asarray(self.posture_rad, dtype=float)
            if posture.shape != (4,) or not np.isfinite(posture).all():
                raise ComplianceError("posture_rad needs 4 finite values")


@dataclass
class ArmCommand:
    """One control cycle's output for one arm (all vectors base axes; joints in order)."""

    arm: str
    stamp_s: float
    mode: str  # the mode in effect ("hold" while the watchdog holds the arm)
    requested_mode: str
    inputs_fresh: bool
    joint_names: tuple[str, ...]
    # Current mode: motor currents [A] after the limits, the request before them, limited mask.
    currents_a: np.ndarray | None
    requested_currents_a: np.ndarray | None
    current_limited: np.ndarray | None
    # Position modes: joint position references [rad].
    positions_rad: np.ndarray | None
    torques_nm: np.ndarray  # joint torques commanded (position modes: kp * error estimate)
    endpoint_position_m: np.ndarray
    equilibrium_m: np.ndarray
    equilibrium_target_m: np.ndarray
    deflection_m: np.ndarray
    spring_force_n: np.ndarray
    profile_force_n: np.ndarray
    profile_active: bool
    target_reached: bool
    current_limit_a: np.ndarray
    messages: list[str] = field(default_factory=list)


class ArmComplianceController:
    """The compliance / endpoint controller of one arm ("left" or "right").

    config: ComplianceConfig (defaults when None).
    gains: calibrated torque gains (mapping of `gain_calibration.load_gains`, or None: 1.0).
    table: the nominal actuator table (default: the installed one).
    urdf: the robot description (default: the installed URDF).
    """

    def __init__(self, arm: str, config: ComplianceConfig | None = None,
                 gains: Mapping | None = None, table: ActuatorTable | None = None,
                 urdf=None):
        from ubot5_force.arm_model import ArmModel, arm_joint_names

        if arm not in ("left", "right"):
            raise ComplianceError(f"unknown arm '{arm}' (left or right)")
        self.arm = arm
        self.config = config or ComplianceConfig()
        self.joint_names = arm_joint_names(arm)
        table = table if table is not None else load_actuator_table()
        self.motor = MotorModel(table, gains, self.joint_names)
        self.thermal = ThermalModel(table, self.joint_names)
        sub = table.subset(self.joint_names)
        self.continuous_current_a = np.asarray(sub.continuous_current_a, dtype=float)
        self.model = ArmModel(urdf)
        self._reference_model = ArmModel(urdf)
        self.lower_limits_rad, self.upper_limits_rad = self._joint_limits()
        self.workspace = self._workspace()
        self.hold_stiffness_a_per_rad = np.asarray(self.config.hold_stiffness_a_per_rad, float)
        stiction = np.zeros(4)
        for i, name in enumerate(self.joint_names):
            entry = (gains or {}).get(name)
            if isinstance(entry, Mapping) and entry.get("stiction_nm") is not None:
                stiction[i] = max(0.0, float(entry["stiction_nm"]))
        self.stiction_nm = stiction
        self._requested_mode = "hold"
        self._active_mode: str | None = None
        self._q = None
        self._qd = np.zeros(4)
        self._last_current_a = np.zeros(4)
        self._blend_from_a = np.zeros(4)
        self._blend_start_s = -math.inf
        self._q_command = None
        self._q_reference = None
        self._posture = None
        self._null_posture = None  # compliant mode's null-space posture [rad]
        self._null_stiffness_nm_per_rad: float | None = None  # `hold_null_posture`'s
        self._sensed_gravity_nm = None
        self._sensed_torque_nm = None
        self._equilibrium: MovingPoint | None = None
        self._equilibrium_target_pending: list | None = None
        self._endpoint: MovingPoint | None = None
        self._profile: ForceProfile | None = None
        self._endpoint_target: np.ndarray | None = None
        self._endpoint_speed = self.config.endpoint_speed_m_s
        self._last_update_s: float | None = None
        self._fresh = True
        self._drawn_current_a: np.ndarray | None = None
        self._watchdog_interrupted = False
        self._last_motion_sign = np.zeros(4)
        self._last_motion_s = np.full(4, -math.inf)

    # -- setup -----------------------------------------------------------------------------
    def _joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        model = self.model.model
        idx = [self.model.joint_q_index(n) for n in self.joint_names]
        return (np.asarray(model.lowerPositionLimit[idx], float),
                np.asarray(model.upperPositionLimit[idx], float))

    def _workspace(self) -> Workspace:
        import pinocchio as pin

        probe = self._reference_model
        probe.update(self.joint_names, [0.0, 0.0, 0.0, -math.pi / 2])
        pin.forwardKinematics(probe.model, probe.data, probe.q)
        shoulder = probe.data.oMi[probe.model.getJointId(self.joint_names[0])].translation.copy()
        reach = float(np.linalg.norm(probe.end_effector_position_base(self.arm) - shoulder))
        c = self.config
        return Workspace(shoulder_m=shoulder, max_reach_m=reach - c.workspace_margin_m,
                         min_reach_m=c.min_reach_m,
                         min_height_m=c.floor_z_m + c.end_effector_radius_m
                         + c.workspace_margin_m)

    def set_body_joints(self, joint_names, positions_rad) -> None:
        """Positions [rad] of joints outside the arm that move it (the trunk)."""
        try:
            self.model.update(joint_names, positions_rad)
            self._reference_model.update(joint_names, positions_rad)
        except ValueError as exc:
            raise ComplianceError(str(exc)) from exc

    def set_gravity_base(self, gravity_base_m_s2) -> None:
        """Gravity in base_link axes [m/s^2] (default (0, 0, -9.81)): on a pitching base the
        model's gravity torques follow the base's tilt (e.g. from the IMU)."""
        try:
            self.model.set_gravity(gravity_base_m_s2)
            self._reference_model.set_gravity(gravity_base_m_s2)
        except ValueError as exc:
            raise ComplianceError(str(exc)) from exc

    # -- commands --------------------------------------------------------------------------
    @property
    def requested_mode(self) -> str:
        return self._requested_mode

    @property
    def mode(self) -> str:
        """The mode in effect (None before the first update)."""
        return self._active_mode

    def set_mode(self, mode: str) -> None:
        """Request "hold", "compliant" or "endpoint"; takes effect at the next update."""
        if mode not in MODES:
            raise ComplianceError(f"unknown mode {mode!r} (expected one of {MODES})")
        self._requested_mode = mode

    def set_equilibrium_target(self, point_base_m, speed_m_s: float | None = None) -> None:
        """Move the spring's equilibrium to `point_base_m` [m] at `speed_m_s` [m/s]."""
        self.set_equilibrium_path([point_base_m], speed_m_s)

    def set_equilibrium_path(self, points_base_m, speed_m_s: float | None = None) -> None:
        """Move the equilibrium through `points_base_m` (N x 3) [m] in order."""
        points = [self.workspace.check(p, f"equilibrium waypoint {i}")
                  for i, p in enumerate(points_base_m)]
        if not points:
            raise ComplianceError("an equilibrium path needs at least one point")
        speed = self.config.equilibrium_speed_m_s if speed_m_s is None else speed_m_s
        _finite_positive(speed, "equilibrium speed [m/s]")
        if self._equilibrium is None:
            self._equilibrium_target_pending = [points, speed]
        else:
            self._equilibrium.set_path(points, speed)

    def set_endpoint_target(self, point_base_m, speed_m_s: float | None = None) -> None:
        """Endpoint mode: move the end-effector to `point_base_m` [m] at `speed_m_s`."""
        target = self.workspace.check(point_base_m, "endpoint target")
        speed = self.config.endpoint_speed_m_s if speed_m_s is None else speed_m_s
        _finite_positive(speed, "endpoint speed [m/s]")
        self._endpoint_target = target
        self._endpoint_speed = float(speed)

    def hold_null_posture(self, stiffness_nm_per_rad: float | None) -> None:
        """Compliant mode: a joint spring of `stiffness_nm_per_rad` [N m/rad] toward the
        posture the arm has now, in the Jacobian's null space (no end-effector force), until
        the next compliant mode entry or a call with None (back to the configuration's
        `null_space_stiffness_nm_per_rad` and posture). For an arm that holds an object:
        left to friction, the elbow's swing about the shoulder-wrist line rotates the
        end-effector sphere, which rolls along the object under its weight."""
        if stiffness_nm_per_rad is None:
            self._null_stiffness_nm_per_rad = None
            return
        k = float(stiffness_nm_per_rad)
        if not (math.isfinite(k) and k >= 0.0):
            raise ComplianceError(f"null-space stiffness must be finite and >= 0 N m/rad, "
                                  f"got {stiffness_nm_per_rad!r}")
        if self._q is None:
            raise ComplianceError("no joint positions yet: cannot hold the null-space posture")
        self._null_stiffness_nm_per_rad = k
        self._null_posture = self._q.copy()

    def start_force_profile(self, direction, magnitude_n: float, ramp_s: float,
                            hold_s: float, now_s: float) -> ForceProfile:
        """Add a ramped push to the spring force (compliant mode only)."""
        if self._requested_mode != "compliant":
            raise ComplianceError(f"a force profile needs compliant mode (now "
                                  f"{self._requested_mode})")
        try:
            self._profile = ForceProfile(direction, magnitude_n, ramp_s, hold_s, now_s)
        except ValueError as exc:
            raise ComplianceError(str(exc)) from exc
        return self._profile

    def cancel_force_profile(self, now_s: float) -> None:
        """Ramp the active profile down from where it is over its ramp time."""
        p = self._profile
        if p is None or p.done(now_s):
            self._profile = None
            return
        self._profile = ForceProfile(p.direction, p.magnitude_at(now_s), p.ramp_s, 0.0,
                                     now_s - p.ramp_s)

    @property
    def force_profile(self) -> ForceProfile | None:
        return self._profile

    @property
    def equilibrium_m(self) -> np.ndarray | None:
        return None if self._equilibrium is None else self._equilibrium.position_m

    # -- the control cycle -----------------------------------------------------------------
    def _vector4(self, values, what: str) -> np.ndarray:
        array = np.asarray(values, dtype=float)
        if array.shape != (4,):
            raise ComplianceError(f"{what}: expected 4 values ({', '.join(self.joint_names)}),"
                                  f" got shape {array.shape}")
        if not np.isfinite(array).all():
            raise ComplianceError(f"{what}: NaN/Inf rejected")
        return array

    def update(self, now_s: float, positions_rad, velocities_rad_s, currents_a=None,
               positions_stamp_s: float | None = None,
               currents_stamp_s: float | None = None) -> ArmCommand:
        """One control cycle at time `now_s` [s].

        positions_rad, velocities_rad_s: encoders (tilt, pan, twist, elbow) [rad], [rad/s];
        currents_a: measured motor currents [A] (None: not available; needed for the
        "sensed" gravity source). The stamps [s] (default `now_s`) feed the watchdog.
        Raises ComplianceError on wrong lengths or NaN/Inf (the state is left unchanged).
        """
        if not math.isfinite(now_s):
            raise ComplianceError("now_s must be finite")
        q = self._vector4(positions_rad, "positions [rad]")
        qd = self._vector4(velocities_rad_s, "velocities [rad/s]")
        measured = None if currents_a is None else self._vector4(currents_a, "currents [A]")
        messages: list[str] = []
        pos_stamp = now_s if positions_stamp_s is None else positions_stamp_s
        cur_stamp = now_s if currents_stamp_s is None else currents_stamp_s
        timeout = self.config.watchdog_timeout_s
        stale = []
        if now_s - pos_stamp > timeout:
            stale.append(f"joint states {1000 * (now_s - pos_stamp):.0f} ms old")
        if measured is not None and now_s - cur_stamp > timeout:
            stale.append(f"motor currents {1000 * (now_s - cur_stamp):.0f} ms old")
        fresh = not stale
        dt = 0.0 if self._last_update_s is None else max(0.0, now_s - self._last_update_s)
        self._last_update_s = now_s
        if fresh or self._q is None:
            self._q, self._qd = q, qd
        q, qd = self._q, (self._qd if fresh else np.zeros(4))
        self.model.update(self.joint_names, q, qd)
        self._drawn_current_a = None
        if measured is not None:
            self._drawn_current_a = measured / self.motor.current_scale
            self.thermal.update(np.abs(measured), max(dt, 1e-6))
            sensed = self.motor.joint_torques_nm(measured, mode="backdriven")
            if self._sensed_torque_nm is None:
                self._sensed_torque_nm = sensed
            else:
                a = min(1.0, dt / SENSED_TORQUE_TIME_CONSTANT_S)
                self._sensed_torque_nm = self._sensed_torque_nm + a * (sensed
                                                                       - self._sensed_torque_nm)
        if not fresh:
            messages.append(f"{self.arm} arm: stale inputs ({'; '.join(stale)}): holding")
        if fresh != self._fresh and fresh:
            messages.append(f"{self.arm} arm: inputs fresh again: resuming "
                            f"{self._requested_mode}")
        self._fresh = fresh
        x = self.model.end_effector_position_base(self.arm)
        if self._equilibrium is None:
            self._equilibrium = MovingPoint(x, self.config.equilibrium_speed_m_s)
        if self._equilibrium_target_pending is not None:
            points, speed = self._equilibrium_target_pending
            self._equilibrium.set_path(points, speed)
            self._equilibrium_target_pending = None
        wanted = self._requested_mode if fresh else "hold"
        if not fresh and self._active_mode == "compliant":
            self._watchdog_interrupted = True  # resume with the equilibrium it had
        if fresh and self._requested_mode != "compliant":
            self._watchdog_interrupted = False
        if wanted != self._active_mode:
            self._enter(wanted, q, now_s)
        mode = self._active_mode
        if mode != "compliant" and not self._watchdog_interrupted:
            self._equilibrium.reset(x, keep_path=True)
        if mode == "compliant":
            return self._compliant(now_s, dt, q, qd, x, messages)
        return self._position(now_s, dt, q, x, mode, messages)

    # -- modes -----------------------------------------------------------------------------
    def _enter(self, mode: str, q: np.ndarray, now_s: float) -> None:
        self._blend_from_a = self._last_current_a.copy()
        self._blend_start_s = now_s
        if mode == "hold":
            self._q_command = q + self._last_current_a / self.hold_stiffness_a_per_rad
        elif mode == "compliant":
            if not self._watchdog_interrupted:  # a requested switch starts at the endpoint
                self.model.update(self.joint_names, q)
                self._equilibrium.reset(self.model.end_effector_position_base(self.arm),
                                        keep_path=True)
                self._sensed_gravity_nm = (None if self._sensed_torque_nm is None
                                           else self._sensed_torque_nm.copy())
                self._null_posture = (np.asarray(self.config.posture_rad, float)
                                      if self.config.posture_rad is not None else q.copy())
                self._null_stiffness_nm_per_rad = None
        elif mode == "endpoint":
            self._q_reference = np.clip(q, self.lower_limits_rad, self.upper_limits_rad)
            self._posture = (np.asarray(self.config.posture_rad, float)
                             if self.config.posture_rad is not None else q.copy())
        if mode != "compliant":
            self._profile = None
        if self._fresh and mode != "hold":
            self._watchdog_interrupted = False
        self._active_mode = mode

    def _blend_weight(self, now_s: float) -> float:
        if self.config.blend_s <= 0:
            return 1.0
        return min(1.0, max(0.0, (now_s - self._blend_start_s) / self.config.blend_s))

    def _current_limit_a(self) -> np.ndarray:
        rated = self.config.current_limit_fraction * self.continuous_current_a
        return np.minimum(rated, self.thermal.allowed_current_a())

    def _motion_direction(self, now_s: float, qd: np.ndarray, tau_spring: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
        """Per joint: the direction it moves or is about to move (-1..1, smooth near 0 spring
        torque) and whether that comes from motion (moving or just stopped)."""
        c = self.config
        moving = np.abs(qd) >= c.moving_velocity_rad_s
        self._last_motion_sign = np.where(moving, np.sign(qd), self._last_motion_sign)
        self._last_motion_s = np.where(moving, now_s, self._last_motion_s)
        recent = (now_s - self._last_motion_s) < c.motion_memory_s
        spring = np.tanh(tau_spring / c.direction_torque_nm)
        return np.where(recent, self._last_motion_sign, spring), recent

    def _friction_compensation_nm(self, direction: np.ndarray, from_motion: np.ndarray
                                  ) -> np.ndarray:
        c = self.config
        fraction = np.where(from_motion, c.coulomb_compensation_fraction,
                            c.friction_compensation_fraction)
        return fraction * self.stiction_nm * direction

    def _currents_for(self, tau_total: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Motor currents [A] for joint torques [N m]: eq. 2.1 (I = tau / (Kt Rg Rp eta))
        where the motor drives the joint's motion, eq. 2.2 (I = tau eta / (Kt Rg Rp)) where
        the load back-drives it, mixed by the direction (-1..1) of that motion. eta is the
        calibrated efficiency; the current-sense scale of the calibration is left out: it
        biases readings, not the servo's current reference."""
        k = self.motor.torque_per_amp_nm
        eta = self.motor.efficiency
        drive = tau_total / (k * eta)
        back = tau_total * eta / k
        w_plus = 0.5 * (1.0 + direction)
        i_plus = np.where(tau_total > 0, drive, back)
        i_minus = np.where(tau_total < 0, drive, back)
        return w_plus * i_plus + (1.0 - w_plus) * i_minus

    def _holding_currents(self, tau: np.ndarray) -> np.ndarray:
        """Centre of the band of currents that hold a load torque at rest [A]."""
        eta = self.motor.efficiency
        return 0.5 * tau * (1.0 / eta + eta) / self.motor.torque_per_amp_nm

    def _compliant(self, now_s, dt, q, qd, x, messages) -> ArmCommand:
        c = self.config
        equilibrium = self._equilibrium.advance(dt)
        jac = self.model.jacobian_base(self.arm)
        velocity = jac @ qd
        deflection = x - equilibrium
        f_spring = spring_force_n(c.springs, deflection, velocity)
        profile = self._profile
        f_profile = np.zeros(3)
        if profile is not None:
            f_profile = profile.force_n(now_s)
            if profile.done(now_s):
                self._profile = None
        tau_drive = jac.T @ (f_spring + f_profile)
        null_stiffness = (c.null_space_stiffness_nm_per_rad
                          if self._null_stiffness_nm_per_rad is None
                          else self._null_stiffness_nm_per_rad)
        if null_stiffness > 0 and self._null_posture is not None:
            null = np.eye(4) - np.linalg.pinv(jac) @ jac
            tau_drive = tau_drive + null.T @ (null_stiffness * (self._null_posture - q))
        tau_lean = tau_drive
        if c.yield_bias_n > 0:
            tau_lean = tau_drive + jac.T @ (c.yield_bias_n * np.asarray(c.yield_direction_base))
        direction, from_motion = self._motion_direction(now_s, qd, tau_lean)
        tau_drive = tau_drive + self._friction_compensation_nm(direction, from_motion)
        if c.gravity_source == "sensed" and self._sensed_gravity_nm is not None:
            tau_gravity = self._sensed_gravity_nm
        else:
            if c.gravity_source == "sensed":
                messages.append(f"{self.arm} arm: no sensed gravity torques (no currents): "
                                "using the model")
            tau_gravity = self.model.gravity_torques_nm(self.arm)
        tau = tau_gravity + tau_drive
        requested = self._currents_for(tau, direction)
        w = self._blend_weight(now_s)
        if w < 1.0:
            requested = w * requested + (1.0 - w) * self._blend_from_a
        limit = self._current_limit_a()
        currents = np.clip(requested, -limit, limit)
        limited = currents != requested
        if limited.any():
            names = [self.joint_names[i] for i in np.flatnonzero(limited)]
            messages.append(f"{self.arm} arm: currents limited on {', '.join(names)}")
        self._last_current_a = currents.copy()
        return ArmCommand(
            arm=self.arm, stamp_s=now_s, mode="compliant", requested_mode=self._requested_mode,
            inputs_fresh=self._fresh, joint_names=self.joint_names, currents_a=currents,
            requested_currents_a=requested, current_limited=limited, positions_rad=None,
            torques_nm=tau, endpoint_position_m=x, equilibrium_m=equilibrium,
            equilibrium_target_m=self._equilibrium.target_m, deflection_m=deflection,
            spring_force_n=f_spring, profile_force_n=f_profile,
            profile_active=self._profile is not None,
            target_reached=self._equilibrium.reached, current_limit_a=limit,
            messages=messages)

    def _position(self, now_s, dt, q, x, mode, messages) -> ArmCommand:
        kp = self.hold_stiffness_a_per_rad
        reached = True
        if mode == "endpoint":
            reached = self._endpoint_cycle(dt, x)
            gravity = self._gravity_at_reference()
            w = self._blend_weight(now_s)
            offset_a = w * self._holding_currents(gravity) + (1.0 - w) * self._blend_from_a
            command = self._q_reference + offset_a / kp
        else:
            command = self._q_command
        command = np.clip(command, self.lower_limits_rad, self.upper_limits_rad)
        servo_current = kp * (command - q)
        # What the servo draws: the measured currents (whoever set its references), else
        # the position-gain estimate.
        self._last_current_a = (servo_current if self._drawn_current_a is None
                                else self._drawn_current_a)
        torque = self.motor.joint_torques_nm(servo_current, mode="driving")
        equilibrium = self._equilibrium.position_m if self._equilibrium is not None else x
        target = (self._endpoint_target if mode == "endpoint" and self._endpoint_target
                  is not None else equilibrium)
        zeros = np.zeros(3)
        return ArmCommand(
            arm=self.arm, stamp_s=now_s, mode=mode, requested_mode=self._requested_mode,
            inputs_fresh=self._fresh, joint_names=self.joint_names, currents_a=None,
            requested_currents_a=None, current_limited=None, positions_rad=command,
            torques_nm=torque, endpoint_position_m=x, equilibrium_m=equilibrium,
            equilibrium_target_m=np.asarray(target, float).copy(), deflection_m=zeros,
            spring_force_n=zeros, profile_force_n=zeros.copy(), profile_active=False,
            target_reached=reached, current_limit_a=self._current_limit_a(),
            messages=messages)

    def _gravity_at_reference(self) -> np.ndarray:
        self._reference_model.update(self.joint_names, self._q_reference)
        return self._reference_model.gravity_torques_nm(self.arm)

    def _endpoint_cycle(self, dt: float, x_measured: np.ndarray) -> bool:
        """Advance the joint reference one step toward the endpoint target; True if there."""
        target = self._endpoint_target
        if target is None:
            return True
        c = self.config
        error = float(np.linalg.norm(target - x_measured))
        if dt <= 0:
            return error <= c.target_tolerance_m
        ref = self._reference_model
        ref.update(self.joint_names, self._q_reference)
        jac = ref.jacobian_base(self.arm)
        speed = min(self._endpoint_speed, error / c.endpoint_time_constant_s)
        dq, _ = endpoint_step_rad(jac, x_measured, target, speed, dt, self._q_reference,
                                  self._posture, c.null_space_gain_per_s,
                                  c.jacobian_damping_m)
        self._q_reference = np.clip(self._q_reference + dq, self.lower_limits_rad,
                                    self.upper_limits_rad)
        return error <= c.target_tolerance_m
