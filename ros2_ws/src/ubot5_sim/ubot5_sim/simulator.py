"""The uBot-5 hardware stand-in, ROS-free: physics, servo layer, sensing errors, fixtures.

`Ubot5Simulator.step()` advances one physics step (default 2 kHz); the on-board servo runs
every step. Everything the robot's software may see comes from `joint_state()`,
`measured_currents_a()` and `odometry`; everything else here is private truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from ubot5_description.actuators import ActuatorTable, load_actuator_table
from ubot5_description.paths import urdf_path as default_urdf_path

from ubot5_sim.contact_model import (
    LinearContact,
    RubberBall,
    draw_end_effector_contacts,
    restitution_damping_n_s_per_m,
)
from ubot5_sim.current_sensing import CurrentSenseBank
from ubot5_sim.friction import transmission_torques
from ubot5_sim.hardware_truth import HardwareTruth, draw_hardware_truth, load_truth_config
from ubot5_sim.imu import ImuReading, SimulatedImu, draw_imu_truth
from ubot5_sim.odometry import DiffDriveOdometry, OdometryDrift
from ubot5_sim.pybullet_world import END_EFFECTOR_LINKS, PyBulletWorld, WallSegment, WorldError
from ubot5_sim.servo import MotorServo, ServoMode

WHEEL_JOINTS = ("left_wheel_joint", "right_wheel_joint")
IMU_LINK = "imu_link"
# In front of the robot in the stand (5 cm from the torso), its base 0.43 m up on a pedestal:
# the end-effectors reach its sides about 5 cm below shoulder height.
DEFAULT_BUCKET_POSITION_M = (0.23, 0.0, 0.43)


class SimCommandError(ValueError):
    """A command the simulator rejects (NaN, unknown joint, wrong lengths, ...)."""


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings. Rates in [Hz], times in [s].

    `mode`: "stand" (base held fixed in a stand), "drive" (free on its wheels, casters keep it
    from pitching over, wheels follow `command_base_velocity`) or "balance" (free on its two
    wheels, which take current commands; the casters retract on the first wheel current).
    """

    physics_rate_hz: float = 2000.0
    mode: str = "stand"
    seed: int = 0
    current_command_timeout_s: float = 0.1
    cmd_vel_timeout_s: float = 0.5
    urdf_path: Path | None = None
    actuators_path: Path | None = None
    truth_config_path: Path | None = None
    initial_positions_rad: dict = field(default_factory=dict)
    # The rubber end-effectors' contact spring [N/m] and damper [N s/m]; None: this robot's
    # rubber balls (hardware truth `end_effector_rubber`, see contact_model.py).
    end_effector_contact_stiffness_n_per_m: float | None = None
    end_effector_contact_damping_n_s_per_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("end_effector_contact_stiffness_n_per_m",
                     "end_effector_contact_damping_n_s_per_m"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0 (or None: the rubber model), "
                                 f"got {value}")


@dataclass
class _EndpointForce:
    force_world_n: np.ndarray
    until_s: float  # math.inf: until cleared


class Ubot5Simulator:
    """One simulated uBot-5 in a PyBullet world."""

    def __init__(self, config: SimConfig | None = None):
        self.config = config or SimConfig()
        if not 1000.0 <= self.config.physics_rate_hz <= 20000.0:
            raise ValueError("physics_rate_hz must be within 1000..20000 Hz")
        self.dt_s = 1.0 / self.config.physics_rate_hz
        urdf = Path(self.config.urdf_path or default_urdf_path())
        self.world = PyBulletWorld(urdf, self.dt_s, self.config.mode)
        self.joint_names = self.world.actuated_joint_names
        self._index = {name: i for i, name in enumerate(self.joint_names)}
        self.table: ActuatorTable = load_actuator_table(self.config.actuators_path).subset(
            self.joint_names)
        self._truth_config = load_truth_config(self.config.truth_config_path)
        self._wheel_idx = [self._index[n] for n in WHEEL_JOINTS]
        self.odometry = DiffDriveOdometry(*self._wheel_geometry(urdf), drift=OdometryDrift())
        self._reset_state(self.config.seed)

    def _wheel_geometry(self, urdf: Path) -> tuple[float, float]:
        import xml.etree.ElementTree as ET

        root = ET.parse(urdf).getroot()
        radius = separation = None
        for link in root.iter("link"):
            if link.get("name") == "left_wheel_link":
                radius = float(link.find("collision/geometry/cylinder").get("radius"))
        for joint in root.iter("joint"):
            if joint.get("name") == "left_wheel_joint":
                separation = 2 * abs(float(joint.find("origin").get("xyz").split()[1]))
        if radius is None or separation is None:
            raise WorldError(f"{urdf}: cannot find the wheel radius and separation")
        return radius, separation

    def _reset_state(self, seed: int) -> None:
        self.seed = seed
        self.truth: HardwareTruth = draw_hardware_truth(seed, self.table, self._truth_config)
        self._rng = np.random.default_rng(seed + 1_000_003)
        self.sensing = CurrentSenseBank(self.truth, self.table, self._rng)
        imu_rng = np.random.default_rng(seed + 2_000_003)
        self.imu = SimulatedImu(draw_imu_truth(self._truth_config, imu_rng),
                                self.world.link_position_in_base(IMU_LINK), imu_rng)
        self.servo = MotorServo(self.table)
        self._set_end_effector_contacts(seed)
        self.time_s = 0.0
        self.steps = 0
        q0 = np.zeros(len(self.joint_names))
        for name, value in self.config.initial_positions_rad.items():
            q0[self._joint_index(name)] = value
        q0 = np.clip(q0, self.world.lower_limits_rad, self.world.upper_limits_rad)
        self.world.set_joint_positions(q0)
        self.servo.hold(np.arange(len(q0)), q0)
        self.servo.set_velocity(self._wheel_idx, np.zeros(2))
        self._q, self._qd = self.world.read_joints()
        self.true_current_a = np.zeros(len(q0))
        self._last_current_command_s = np.full(len(q0), -math.inf)
        self._cmd_vel_until_s = -math.inf
        self._endpoint_forces: dict[str, _EndpointForce] = {}
        self.odometry.reset(seed)
        self.odometry.update(self._q[self._wheel_idx[0]], self._q[self._wheel_idx[1]], 0.0)
        self._update_imu(0.0)
        self.timeouts: list[str] = []

    def _set_end_effector_contacts(self, seed: int) -> None:
        radius = self.world.link_sphere_radius_m(END_EFFECTOR_LINKS["right"])
        rubber = draw_end_effector_contacts(seed, self._truth_config, radius,
                                            tuple(END_EFFECTOR_LINKS))
        stiffness = self.config.end_effector_contact_stiffness_n_per_m
        damping = self.config.end_effector_contact_damping_n_s_per_m
        mass = float(self._truth_config["end_effector_rubber"]["reference_mass_kg"])
        self.end_effector_rubber: dict[str, RubberBall] = {}
        self.end_effector_contact: dict[str, LinearContact] = {}
        for arm, (ball, contact) in rubber.items():
            k = contact.stiffness_n_per_m if stiffness is None else stiffness
            if damping is not None:
                d = damping
            elif stiffness is None:
                d = contact.damping_n_s_per_m
            else:
                d = restitution_damping_n_s_per_m(k, mass, ball.restitution)
            self.end_effector_rubber[arm] = ball
            self.end_effector_contact[arm] = LinearContact(k, d)
            self.world.set_link_contact(END_EFFECTOR_LINKS[arm], k, d)

    def reset(self, seed: int | None = None) -> None:
        """Back to the zero posture at t = 0, objects removed; optionally a new robot (seed)."""
        self.world.reset()
        self._reset_state(self.seed if seed is None else seed)

    # Stepping -------------------------------------------------------------------------------
    def step(self, count: int = 1) -> None:
        """Advance `count` physics steps of `dt_s` [s] each."""
        truth = self.truth
        torque_per_amp = self.table.torque_per_amp_nm
        self._check_timeouts()
        for _ in range(count):
            current = self.servo.current_command(self._q, self._qd)
            tau_applied, friction_limit = transmission_torques(
                torque_per_amp * current, self._qd, truth.efficiency_true, truth.stiction_nm,
                truth.coulomb_nm, truth.viscous_nm_s_per_rad)
            self.world.apply_joint_torques(tau_applied, friction_limit)
            self._apply_endpoint_forces()
            self.world.step()
            self.true_current_a = current
            self.time_s += self.dt_s
            self.steps += 1
            self._q, self._qd = self.world.read_joints()
        # Heating has time constants of seconds: once per call is exact enough.
        self.sensing.update_thermal(self.true_current_a, count * self.dt_s)
        self.odometry.update(self._q[self._wheel_idx[0]], self._q[self._wheel_idx[1]],
                             count * self.dt_s)
        self._update_imu(count * self.dt_s)

    def _update_imu(self, elapsed_s: float) -> None:
        if self.config.mode == "stand" and elapsed_s > 0:
            return  # the base is fixed: the IMU's inputs never change
        linear, angular = self.world.base_velocity()
        self.imu.update(self.world.rotation_world_from_base(), linear, angular, elapsed_s)

    def _check_timeouts(self) -> None:
        """Once per `step()` call: stale current commands and cmd_vel fall back to holding."""
        current_mode = self.servo.mode == ServoMode.CURRENT
        if current_mode.any():
            stale = current_mode & (self.time_s - self._last_current_command_s
                                    > self.config.current_command_timeout_s)
            if stale.any():
                idx = np.flatnonzero(stale)
                self.servo.hold(idx, self._q[idx])
                self.timeouts.append(
                    "no current command for "
                    f"{self.config.current_command_timeout_s * 1000:.0f} ms: holding position of "
                    + ", ".join(self.joint_names[i] for i in idx))
        if self.time_s > self._cmd_vel_until_s and np.any(
                self.servo.velocity_ref_rad_s[self._wheel_idx] != 0.0):
            self.servo.set_velocity(self._wheel_idx, np.zeros(2))

    def _apply_endpoint_forces(self) -> None:
        for arm, applied in list(self._endpoint_forces.items()):
            if self.time_s >= applied.until_s:
                del self._endpoint_forces[arm]
                continue
            self.world.apply_link_force(END_EFFECTOR_LINKS[arm], applied.force_world_n)

    # What the robot's software sees ---------------------------------------------------------
    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Encoder positions [rad] and velocities [rad/s], in `joint_names` order."""
        return self._q.copy(), self._qd.copy()

    def measured_currents_a(self) -> np.ndarray:
        """Motor currents as the H-bridge current sense and 12-bit ADC report them [A]."""
        return self.sensing.read(self.true_current_a)

    def imu_reading(self) -> ImuReading:
        """The chassis IMU: specific force [m/s^2] (averaged over the last step() call) and
        angular velocity [rad/s], imu_link axes, with this robot's biases and noise."""
        return self.imu.read()

    # Commands -------------------------------------------------------------------------------
    def _joint_index(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError as exc:
            raise SimCommandError(f"unknown joint '{name}' (known: {', '.join(self.joint_names)})"
                                  ) from exc

    def _checked(self, names, values, what: str, wheels_allowed: bool = False
                 ) -> tuple[np.ndarray, np.ndarray]:
        names = list(names)
        values = np.asarray(values, dtype=float)
        if values.ndim != 1 or len(names) != len(values):
            raise SimCommandError(f"{what}: {len(names)} joint names but {values.size} values")
        if len(names) == 0:
            raise SimCommandError(f"{what}: no joints named")
        if len(set(names)) != len(names):
            raise SimCommandError(f"{what}: joint names repeated")
        if not np.all(np.isfinite(values)):
            raise SimCommandError(f"{what}: NaN or Inf values rejected")
        idx = np.array([self._joint_index(n) for n in names])
        if not wheels_allowed and any(self.joint_names[i] in WHEEL_JOINTS for i in idx):
            if self.config.mode == "balance":
                raise SimCommandError(f"{what}: in balance mode the wheels take current commands")
            raise SimCommandError(f"{what}: wheels are commanded through cmd_vel")
        return idx, values

    def command_positions(self, names, positions_rad, velocities_rad_s=None) -> list[str]:
        """Position mode for the named joints; out-of-limit targets are clipped.

        Returns warnings about clipped values (empty when none were clipped).
        """
        idx, q_ref = self._checked(names, positions_rad, "position command")
        lower, upper = self.world.lower_limits_rad[idx], self.world.upper_limits_rad[idx]
        clipped = np.clip(q_ref, lower, upper)
        qd_ref = None
        if velocities_rad_s is not None and len(velocities_rad_s):
            _, qd_ref = self._checked(names, velocities_rad_s, "position command velocities")
        self.servo.set_position(idx, clipped, qd_ref)
        return [f"{self.joint_names[i]}: {q:.3f} rad outside [{lo:.3f}, {hi:.3f}], clipped"
                for i, q, lo, hi in zip(idx, q_ref, lower, upper) if not lo <= q <= hi]

    def command_currents(self, names, currents_a) -> list[str]:
        """Current (torque) mode; references beyond the servo's current limit are clipped.

        The joints return to position hold unless commands keep arriving
        (`current_command_timeout_s`). In balance mode the wheels take current commands too
        and the first one retracts the casters.
        """
        idx, i_ref = self._checked(names, currents_a, "current command",
                                   wheels_allowed=self.config.mode == "balance")
        if self.world.casters_down and any(i in self._wheel_idx for i in idx) and (
                self.config.mode == "balance"):
            self.world.retract_casters()
        limit = self.servo.current_limit_a[idx]
        self.servo.set_current(idx, np.clip(i_ref, -limit, limit))
        self._last_current_command_s[idx] = self.time_s
        return [f"{self.joint_names[i]}: {c:.3f} A beyond the servo limit {lim:.1f} A, clipped"
                for i, c, lim in zip(idx, i_ref, limit) if abs(c) > lim]

    def command_base_velocity(self, linear_m_s: float, angular_rad_s: float) -> list[str]:
        """Body twist for the wheels' velocity servos, held for `cmd_vel_timeout_s`.

        Not in balance mode, where the balance controller drives the wheels' currents.
        """
        if self.config.mode == "balance":
            raise SimCommandError("cmd_vel: in balance mode the wheels take current commands "
                                  "(from the balance controller)")
        if not (math.isfinite(linear_m_s) and math.isfinite(angular_rad_s)):
            raise SimCommandError("cmd_vel: NaN or Inf rejected")
        left, right = self.odometry.wheel_velocities_for(linear_m_s, angular_rad_s)
        limit = float(np.min(self.world.max_velocity_rad_s[self._wheel_idx]))
        scale = max(1.0, abs(left) / limit, abs(right) / limit)
        self.servo.set_velocity(self._wheel_idx, np.array([left, right]) / scale)
        self._cmd_vel_until_s = self.time_s + self.config.cmd_vel_timeout_s
        if scale > 1.0:
            return [f"cmd_vel needs wheel speeds beyond {limit:.1f} rad/s: "
                    f"scaled by {1 / scale:.2f}"]
        return []

    # Fixtures (evaluation only) -------------------------------------------------------------
    def apply_endpoint_force(self, arm: str, force_n, frame: str = "base_link",
                             duration_s: float = 0.0) -> None:
        """The string-and-weights rig: a known force at an end-effector centre [N]."""
        if arm not in END_EFFECTOR_LINKS:
            raise SimCommandError(f"unknown arm '{arm}' (left or right)")
        force = np.asarray(force_n, dtype=float)
        if force.shape != (3,) or not np.all(np.isfinite(force)):
            raise SimCommandError("force must be 3 finite components [N]")
        if not math.isfinite(duration_s) or duration_s < 0:
            raise SimCommandError("duration must be >= 0 s")
        if frame in ("", "base_link"):
            force = self.world.rotation_world_from_base() @ force
        elif frame != "world":
            raise SimCommandError(f"unknown frame '{frame}' (base_link or world)")
        until = self.time_s + duration_s if duration_s > 0 else math.inf
        self._endpoint_forces[arm] = _EndpointForce(force, until)

    def clear_endpoint_force(self, arm: str) -> None:
        if arm not in END_EFFECTOR_LINKS:
            raise SimCommandError(f"unknown arm '{arm}' (left or right)")
        self._endpoint_forces.pop(arm, None)

    def applied_endpoint_forces_world_n(self) -> dict[str, np.ndarray]:
        """Truth: the fixture force on each arm now (zero when none) [N], world frame."""
        forces = {}
        for arm in END_EFFECTOR_LINKS:
            applied = self._endpoint_forces.get(arm)
            active = applied is not None and self.time_s < applied.until_s
            forces[arm] = applied.force_world_n.copy() if active else np.zeros(3)
        return forces

    def spawn_walls(self, segments: list[WallSegment], thickness_m: float = 0.05,
                    height_m: float = 0.8) -> list[str]:
        return self.world.spawn_walls(segments, thickness_m, height_m)

    def spawn_bucket(self, diameter_m: float = 0.2032, height_m: float = 0.25,
                     mass_kg: float = 1.88, lateral_friction: float = 0.8,
                     position_m=DEFAULT_BUCKET_POSITION_M) -> str:
        """The thesis's bucket (6.3: about 8 in across, 1.88 kg): a cylinder with its base
        centre at `position_m` (world) [m]; above the floor it stands on a fixed pedestal."""
        return self.world.spawn_bucket(diameter_m, height_m, mass_kg, lateral_friction,
                                       np.asarray(position_m, dtype=float))

    def bucket_pose(self) -> tuple[str, np.ndarray, np.ndarray] | None:
        """Truth (evaluation only): the newest bucket's name, centre-of-mass position [m] and
        orientation (x, y, z, w) in the world frame; None when there is no bucket."""
        buckets = [n for n in self.world.object_names() if n.startswith("bucket_")]
        if not buckets:
            return None
        name = max(buckets, key=lambda n: int(n.rsplit("_", 1)[1]))
        position, orientation = self.world.object_pose(name)
        return name, position, orientation

    def remove_objects(self, names=None) -> int:
        return self.world.remove_objects(list(names) if names else None)

    def close(self) -> None:
        self.world.close()
