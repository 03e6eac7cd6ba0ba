"""Balance controller of the uBot-5: LQR on the wheeled inverted pendulum, tracking a body twist.

Per control period (500 Hz by default):
  1. pitch and pitch rate from the IMU (`PitchEstimator`), the forward travel and speed of the
     axle and the yaw from the wheel encoders (wheel angles are relative to the body, so the
     axle's travel is r (mean wheel angle + pitch));
  2. the reference: the commanded speed and turn rate, ramped at `max_acceleration_m_s2`
     (reached with `max_jerk_m_s3`, so the lean that the acceleration needs builds up
     smoothly: a lean is only reached by first rolling the other way) and
     `max_angular_acceleration_rad_s2`, integrated into a moving reference position and yaw;
     the steady lean and torque an acceleration needs are fed forward;
  3. total wheel torque u = u_ff - K_pitch [x - x_ref, d - d_ff, v - v_ref, d', z] and
     differential torque -K_yaw [yaw - yaw_ref, w - w_ref], from discrete LQR designs of the
     pendulum of the current arm posture (`BalanceModel`; `set_posture` re-derives the model
     and the gains when the posture changes), d the pitch from the posture's equilibrium and
     z the integral of x - x_ref: a load in the hands, a push against a wall or a model error
     moves the true equilibrium, which only a lean the model does not predict can hold; the
     integral finds that lean and brings the robot back to its reference (anti-windup: z
     stops while the current limit is reached, and its lean is bounded by
     `max_integral_lean_rad`);
  4. wheel currents from the torques through the nominal motor model (eq. 2.1 where the
     motor drives the wheel, 2.2 where the wheel back-drives the motor), pitch first when
     the current limit is reached;
  4b. optional: a sensed load (`set_load_feedforward`: the horizontal force and the moment
     about the axle of the forces on the hands, gravity-aligned, e.g. from the force
     estimator) adds its static lean and wheel torque to the feed-forward, so the robot does
     not first roll until the integral finds them;
  4c. optional: a held object (`set_payload`: its sensed mass at the hands) becomes part of
     the pendulum's body: the equilibrium (the combined centre of mass above the axle) and
     the gains are re-derived with it, so the robot leans back under a weight ahead of the
     axle as the weight comes on. `hold_position_here` moves the position reference to where
     the axle is and `freeze_integral` stops the position integral: while the hands hold an
     object that still stands on a support the robot is tethered to it and an integral
     would wind up against the tether (and throw the robot when the object lifts off);
  4d. the external load on the body (`LoadObserver`: the forward force and the moment about
     the axle the bare pendulum of the posture does not explain, e.g. an object's weight in
     the hands) is estimated every period and reported in the output (`load_force_n`,
     `load_moment_nm`); the controller does not act on it itself;
  5. fall detection: beyond `fall_pitch_rad` from the equilibrium for `fall_time_s` the
     controller declares a fall and commands 0 A until `reset()`. Leaning on something
     (more than `leaning_pitch_rad` from the equilibrium, the wheels at the current limit
     and the axle still, below `leaning_speed_m_s`, for `leaning_time_s`: e.g. a robot that
     reversed into a wall and lies back on it; 2.4 N m of wheel torque cannot lift the body
     off) is reported as `leaning` in the output; the controller keeps going, since the
     saturated wheels are what keeps the robot from sliding down the wall (with the motors
     stopped it falls).

ROS-free; SI units. Wheel arrays are (left, right).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ubot5_driver.balance_model import BalanceModel, Payload, PendulumParameters
from ubot5_driver.load_observer import LoadObserver
from ubot5_driver.pitch_estimator import PitchEstimator


class BalanceControllerError(ValueError):
    """Bad configuration or input (NaN, wrong lengths, non-positive time step)."""


@dataclass(frozen=True)
class BalanceConfig:
    """Tuning of the balance controller. Rates [Hz], times [s], angles [rad]."""

    rate_hz: float = 500.0
    # LQR weights: 1 / (acceptable deviation)^2 per state, 1 / (acceptable torque)^2.
    position_tolerance_m: float = 0.3
    pitch_tolerance_rad: float = 0.05
    speed_tolerance_m_s: float = 0.3
    pitch_rate_tolerance_rad_s: float = 0.5
    torque_tolerance_nm: float = 1.5
    position_integral_tolerance_m_s: float = 0.3
    max_integral_lean_rad: float = 0.3
    max_load_lean_rad: float = 0.3  # bound of the sensed-load feed-forward lean
    yaw_tolerance_rad: float = 0.2
    yaw_rate_tolerance_rad_s: float = 0.5
    yaw_torque_tolerance_nm: float = 0.5
    # Reference shaping and limits.
    max_speed_m_s: float = 1.0
    max_turn_rate_rad_s: float = 2.0
    max_acceleration_m_s2: float = 0.6
    max_jerk_m_s3: float = 1.5
    speed_approach_gain_1_s: float = 2.0  # acceleration = this x the speed still to go
    max_angular_acceleration_rad_s2: float = 3.0
    max_position_error_m: float = 0.3  # beyond it the reference is dragged along (after pushes)
    max_yaw_error_rad: float = 0.5
    command_timeout_s: float = 0.5  # no twist command for this long: stop
    # Motors.
    max_wheel_current_a: float = 3.0
    blend_velocity_rad_s: float = 0.5  # eq. 2.1 <-> 2.2 blended across +-this wheel speed
    # Falls.
    fall_pitch_rad: float = 0.5
    fall_time_s: float = 0.05
    leaning_pitch_rad: float = 0.1  # leaning on something: this far from the equilibrium ...
    leaning_speed_m_s: float = 0.05  # ... the axle slower than this, the wheels saturated ...
    leaning_time_s: float = 2.0  # ... for this long
    # Pitch estimator.
    estimator_correction_gain_1_s: float = 2.0
    estimator_bias_gain_1_s2: float = 0.5
    posture_tolerance_rad: float = 0.01  # re-derive model and gains beyond this change
    payload_mass_tolerance_kg: float = 0.03  # ... or a payload mass change beyond this
    payload_position_tolerance_m: float = 0.01  # ... or a payload move beyond this
    load_observer_gain_1_s: float = 10.0  # the external-load estimate's bandwidth

    def __post_init__(self):
        for name, value in self.__dict__.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise BalanceControllerError(f"{name} must be finite and > 0, got {value!r}")


@dataclass(frozen=True)
class WheelState:
    """Wheel encoders: joint angles [rad] and velocities [rad/s] (relative to the body)."""

    angles_rad: tuple[float, float]
    velocities_rad_s: tuple[float, float]


@dataclass(frozen=True)
class BalanceOutput:
    currents_a: np.ndarray  # (left, right) wheel motor currents [A]
    torques_nm: np.ndarray  # (left, right) wheel torques the currents are meant to give [N m]
    pitch_rad: float  # estimated body pitch
    pitch_rate_rad_s: float
    equilibrium_pitch_rad: float
    gyro_bias_rad_s: float  # the estimator's gyro bias about y
    speed_m_s: float  # axle forward speed from the encoders and gyro
    turn_rate_rad_s: float
    speed_ref_m_s: float
    turn_rate_ref_rad_s: float
    position_error_m: float  # x - x_ref
    fallen: bool
    saturated: bool
    leaning: bool = False  # on an obstacle (see the module's docstring, 5.)
    load_force_n: float = 0.0  # external forward force on the body (4d.) [N]
    load_moment_nm: float = 0.0  # external moment about the axle, + pitching forward [N m]


@dataclass
class Gains:
    """The posture's pendulum and its LQR gains."""

    params: PendulumParameters
    pitch_gain: np.ndarray  # (5,) on [x, d, v, d', integral of x]
    yaw_gain: np.ndarray  # (2,) on [yaw, yaw rate]
    pitch_closed_loop_poles: np.ndarray = field(repr=False)  # discrete, |z| < 1 when stable
    yaw_closed_loop_poles: np.ndarray = field(repr=False)


def _expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring a Taylor series (numpy only: scipy's expm
    and ARE solvers run multi-threaded LAPACK that takes tens of ms for these small matrices
    on a loaded machine, which a 500 Hz loop re-deriving its gains cannot afford)."""
    norm = np.max(np.sum(np.abs(m), axis=1))
    squarings = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0.25 else 0
    scaled = m / 2.0**squarings
    result = np.eye(len(m))
    term = np.eye(len(m))
    for k in range(1, 14):
        term = term @ scaled / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def discretise(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of x' = A x + B u over `dt_s` [s]."""
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a
    block[:n, n:] = b
    exp = _expm(block * dt_s)
    return exp[:n, :n], exp[:n, n:]


def solve_dare(a_d: np.ndarray, b_d: np.ndarray, q: np.ndarray, r: np.ndarray,
               iterations: int = 60, tolerance: float = 1e-12) -> np.ndarray:
    """Stabilising solution P of the discrete algebraic Riccati equation, by the
    structure-preserving doubling algorithm (quadratic convergence; numpy only)."""
    n = len(a_d)
    a_k = a_d.copy()
    g_k = b_d @ np.linalg.solve(r, b_d.T)
    h_k = q.copy()
    eye = np.eye(n)
    for _ in range(iterations):
        w = np.linalg.inv(eye + g_k @ h_k)
        a_w = a_k @ w
        h_next = h_k + a_k.T @ h_k @ w @ a_k
        g_k = g_k + a_w @ g_k @ a_k.T
        a_k = a_w @ a_k
        converged = np.max(np.abs(h_next - h_k)) <= tolerance * max(1.0, np.max(np.abs(h_next)))
        h_k = 0.5 * (h_next + h_next.T)
        if converged:
            return h_k
    raise BalanceControllerError("the Riccati equation did not converge (unstabilisable?)")


def discrete_lqr(a_d: np.ndarray, b_d: np.ndarray, q: np.ndarray, r: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Gain K of u = -K x minimising sum x'Qx + u'Ru, and the closed-loop poles."""
    p = solve_dare(a_d, b_d, q, r)
    k = np.linalg.solve(r + b_d.T @ p @ b_d, b_d.T @ p @ a_d)
    return k, np.linalg.eigvals(a_d - b_d @ k)


def pitch_plant(params: PendulumParameters) -> tuple[np.ndarray, np.ndarray]:
    """The pitch loop's plant: the pendulum's [x, d, x', d'] and the integral of x."""
    a4, b4 = params.pitch_dynamics()
    a = np.zeros((5, 5))
    a[:4, :4] = a4
    a[4, 0] = 1.0
    return a, np.vstack([b4, [[0.0]]])


def design_gains(params: PendulumParameters, config: BalanceConfig) -> Gains:
    """Discrete LQR gains for the pitch and yaw loops at the control period."""
    dt = 1.0 / config.rate_hz
    a_d, b_d = discretise(*pitch_plant(params), dt)
    q = np.diag(np.array([config.position_tolerance_m, config.pitch_tolerance_rad,
                          config.speed_tolerance_m_s, config.pitch_rate_tolerance_rad_s,
                          config.position_integral_tolerance_m_s]) ** -2.0)
    k_pitch, poles_pitch = discrete_lqr(a_d, b_d, q, np.array([[config.torque_tolerance_nm**-2]]))
    a, b = params.yaw_dynamics()
    a_d, b_d = discretise(a, b, dt)
    q = np.diag(np.array([config.yaw_tolerance_rad, config.yaw_rate_tolerance_rad_s]) ** -2.0)
    k_yaw, poles_yaw = discrete_lqr(a_d, b_d, q, np.array([[config.yaw_torque_tolerance_nm**-2]]))
    return Gains(params, k_pitch[0], k_yaw[0], poles_pitch, poles_yaw)


def acceleration_feedforward(params: PendulumParameters, acceleration_m_s2: float
                             ) -> tuple[float, float]:
    """Total wheel torque [N m] and lean from the equilibrium [rad] that hold a constant
    forward acceleration [m/s^2] (the pendulum's two equations with d'' = 0)."""
    m, lever, r = params.body_mass_kg, params.com_distance_m, params.wheel_radius_m
    translating = m + params.wheel_mass_kg + params.wheel_spin_inertia_kg_m2 / r**2
    torque = r * translating * acceleration_m_s2
    lean = (m * lever * acceleration_m_s2 + torque) / (m * 9.81 * lever)
    return torque, lean


class BalanceController:
    """One robot's balance loop. Call `step()` once per control period."""

    def __init__(self, model: BalanceModel, torque_per_amp_nm, efficiency,
                 config: BalanceConfig | None = None):
        self.config = config or BalanceConfig()
        self.model = model
        self.dt_s = 1.0 / self.config.rate_hz
        k = np.asarray(torque_per_amp_nm, dtype=float)
        eta = np.asarray(efficiency, dtype=float)
        if k.shape != (2,) or eta.shape != (2,) or np.any(k <= 0) or np.any(eta <= 0) or np.any(
                eta > 1) or not np.all(np.isfinite(k)):
            raise BalanceControllerError("need 2 positive torque_per_amp_nm and 2 efficiencies "
                                         "in (0, 1] (left, right wheel)")
        self._torque_per_amp_nm = k
        self._efficiency = eta
        self.estimator = PitchEstimator(self.config.estimator_correction_gain_1_s,
                                        self.config.estimator_bias_gain_1_s2)
        self._posture: dict[str, float] = {}
        self._payload: Payload | None = None
        self._bare_params = model.parameters()  # the posture's pendulum without a payload
        self.gains = design_gains(self._bare_params, self.config)
        self.load_observer = LoadObserver(self.config.load_observer_gain_1_s)
        self.reset()

    # Posture -----------------------------------------------------------------------------
    def set_posture(self, positions_rad: Mapping[str, float]) -> bool:
        """Trunk and arm joint angles [rad]; re-derives the pendulum and the gains when any
        moved by more than `posture_tolerance_rad`. Returns True when it did."""
        changed = any(abs(value - self._posture.get(name, 0.0)) > self.config.posture_tolerance_rad
                      for name, value in positions_rad.items() if name in self.model.joint_names)
        if not changed:
            return False
        posture = {n: float(v) for n, v in positions_rad.items() if n in self.model.joint_names}
        self._bare_params = self.model.parameters(posture)
        self.gains = design_gains(self._bare_params if self._payload is None else
                                  self.model.parameters(posture, self._payload), self.config)
        self._posture = posture
        return True

    def set_payload(self, mass_kg: float, position_base_m=(0.0, 0.0, 0.0)) -> bool:
        """A held object: its mass [kg] (0 drops it) as a point at `position_base_m` (base_link)
        [m]. Re-derives the pendulum and the gains when the mass changed by more than
        `payload_mass_tolerance_kg` or the point moved by more than
        `payload_position_tolerance_m` since the last re-derivation; True when it did."""
        position = _vector(position_base_m, 3, "payload position [m]")
        if not (math.isfinite(mass_kg) and mass_kg >= 0.0):
            raise BalanceControllerError(f"payload mass must be finite and >= 0, got {mass_kg}")
        old = self._payload or Payload(0.0, (0.0, 0.0, 0.0))
        c = self.config
        moved = np.linalg.norm(position - np.asarray(old.position_base_m))
        if (abs(mass_kg - old.mass_kg) <= c.payload_mass_tolerance_kg
                and (moved <= c.payload_position_tolerance_m or mass_kg == 0.0)):
            return False
        self._payload = Payload(float(mass_kg), tuple(position)) if mass_kg > 0.0 else None
        self.gains = design_gains(self.model.parameters(self._posture, self._payload), c)
        return True

    def retune(self, config: BalanceConfig) -> None:
        """New tuning (e.g. a position hold while probing, a softer one while carrying); the
        state (estimate, references, integral) is kept and the gains re-derived. The control
        rate must stay the same."""
        if config.rate_hz != self.config.rate_hz:
            raise BalanceControllerError("retune: the control rate cannot change")
        self.config = config
        self.gains = design_gains(self.gains.params, config)
        self.load_observer.gain_1_s = config.load_observer_gain_1_s

    @property
    def payload(self) -> Payload | None:
        return self._payload

    def hold_position_here(self) -> None:
        """Take the axle's present position as the reference (speed reference and
        commanded twist to 0): what the robot leant against before does not pull it back."""
        self._x_ref = None
        self._speed_ref = 0.0
        self._acceleration_ref = 0.0
        self._command = (0.0, self._command[1])

    def freeze_integral(self, frozen: bool) -> None:
        """Stop (True) or resume (False) the position integral; its lean is kept."""
        self._integral_frozen = bool(frozen)

    # State -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Start over (after a fall, or when the robot is put back upright)."""
        self.estimator.reset()
        self.fallen = False
        self._beyond_s = 0.0
        self._leaning_s = 0.0
        self._x_ref = None
        self._yaw_ref = None
        self._speed_ref = 0.0
        self._acceleration_ref = 0.0
        self._turn_ref = 0.0
        self._command = (0.0, 0.0)
        self._command_age_s = math.inf
        self._last_speed = None
        self._forward_acceleration = 0.0
        self._integral_m_s = 0.0
        self._was_saturated = False
        self._integral_frozen = False
        self._load = (0.0, 0.0)
        self._last_torque_nm = 0.0
        self.load_observer.reset()

    def set_load_feedforward(self, horizontal_force_n: float, moment_about_axle_nm: float
                             ) -> None:
        """External forces on the body the robot senses (a load in the hands, a push), in
        gravity-aligned axes: their total forward force [N] and their moment about the axle
        [N m] (positive pitching forward). Statically they need the wheel torque -r F and a
        lean d with m g l sin d = -(moment + r F) (the moment about the wheels' floor
        contact), both fed forward until the next call; (0, 0) switches it off."""
        if not (math.isfinite(horizontal_force_n) and math.isfinite(moment_about_axle_nm)):
            raise BalanceControllerError("load feed-forward: NaN/Inf rejected")
        self._load = (float(horizontal_force_n), float(moment_about_axle_nm))

    def load_feedforward(self, params: PendulumParameters) -> tuple[float, float]:
        """(wheel torque [N m], lean [rad]) of the sensed load for a posture's pendulum."""
        force, moment = self._load
        if force == 0.0 and moment == 0.0:
            return 0.0, 0.0
        r = params.wheel_radius_m
        ratio = -(moment + r * force) / (params.body_mass_kg * 9.81 * params.com_distance_m)
        lean = math.asin(max(-1.0, min(1.0, ratio)))
        bound = self.config.max_load_lean_rad
        return -r * force, max(-bound, min(bound, lean))

    def command_twist(self, linear_m_s: float, angular_rad_s: float) -> None:
        """The body twist to track (cmd_vel); clipped to the configured maxima."""
        if not (math.isfinite(linear_m_s) and math.isfinite(angular_rad_s)):
            raise BalanceControllerError("twist: NaN/Inf rejected")
        c = self.config
        self._command = (float(np.clip(linear_m_s, -c.max_speed_m_s, c.max_speed_m_s)),
                         float(np.clip(angular_rad_s, -c.max_turn_rate_rad_s,
                                       c.max_turn_rate_rad_s)))
        self._command_age_s = 0.0

    # The control period --------------------------------------------------------------------
    def step(self, gyro_rad_s, accel_m_s2, wheels: WheelState,
             elapsed_s: float | None = None) -> BalanceOutput:
        """One period: IMU sample (gyro, accelerometer in the IMU frame, 3 each) and wheel
        encoders in; wheel currents out. `elapsed_s` [s]: time since the previous sample when
        it is not the nominal period (a sample was lost); within 0.2x..10x the period."""
        gyro = _vector(gyro_rad_s, 3, "gyro [rad/s]")
        accel = _vector(accel_m_s2, 3, "accelerometer [m/s^2]")
        angles = _vector(wheels.angles_rad, 2, "wheel angles [rad]")
        wheel_rates = _vector(wheels.velocities_rad_s, 2, "wheel velocities [rad/s]")
        dt = self.dt_s
        if elapsed_s is not None:
            if not (math.isfinite(elapsed_s) and 0.2 * dt <= elapsed_s <= 10 * dt):
                raise BalanceControllerError(
                    f"elapsed time {elapsed_s * 1000:.2f} ms outside 0.2..10 control periods")
            dt = float(elapsed_s)
        c, g = self.config, self.gains
        p = g.params
        r, s = p.wheel_radius_m, p.wheel_separation_m

        estimate = self.estimator.update(gyro[1], accel[0], accel[2], dt,
                                         self._forward_acceleration)
        pitch, pitch_rate = estimate.pitch_rad, estimate.pitch_rate_rad_s
        x = r * (angles.mean() + pitch)
        speed = r * (wheel_rates.mean() + pitch_rate)
        yaw = r * (angles[1] - angles[0]) / s
        turn_rate = r * (wheel_rates[1] - wheel_rates[0]) / s
        if self._last_speed is not None:  # the IMU point's forward acceleration, smoothed
            raw = (speed - self._last_speed) / dt
            self._forward_acceleration += 0.1 * (raw - self._forward_acceleration)
        self._last_speed = speed
        bare = self._bare_params
        load = self.load_observer.update(bare, pitch - bare.equilibrium_pitch_rad, speed,
                                         pitch_rate, self._last_torque_nm, dt)

        lean = pitch - p.equilibrium_pitch_rad
        self._beyond_s = self._beyond_s + dt if abs(lean) > c.fall_pitch_rad else 0.0
        leaning = (self._was_saturated and abs(lean) > c.leaning_pitch_rad
                   and abs(speed) < c.leaning_speed_m_s)
        self._leaning_s = self._leaning_s + dt if leaning else 0.0
        if self._beyond_s >= c.fall_time_s:
            self.fallen = True
        if self.fallen:
            self._last_torque_nm = 0.0
            zero = np.zeros(2)
            return BalanceOutput(zero, zero, pitch, pitch_rate, p.equilibrium_pitch_rad,
                                 estimate.gyro_bias_rad_s, speed, turn_rate, 0.0, 0.0, 0.0,
                                 True, False)

        # Reference: ramped twist, integrated; dragged along when the robot is pushed far.
        self._command_age_s += dt
        target_speed, target_turn = (self._command if self._command_age_s <= c.command_timeout_s
                                     else (0.0, 0.0))
        wanted = float(np.clip(c.speed_approach_gain_1_s * (target_speed - self._speed_ref),
                               -c.max_acceleration_m_s2, c.max_acceleration_m_s2))
        self._acceleration_ref += float(np.clip(wanted - self._acceleration_ref,
                                                -c.max_jerk_m_s3 * dt, c.max_jerk_m_s3 * dt))
        self._speed_ref += self._acceleration_ref * dt
        self._turn_ref += float(np.clip(target_turn - self._turn_ref,
                                        -c.max_angular_acceleration_rad_s2 * dt,
                                        c.max_angular_acceleration_rad_s2 * dt))
        acceleration_ref = self._acceleration_ref
        if self._x_ref is None:
            self._x_ref = x
            if self._yaw_ref is None:
                self._yaw_ref = yaw
        self._x_ref += self._speed_ref * dt
        self._yaw_ref += self._turn_ref * dt
        self._x_ref = float(np.clip(self._x_ref, x - c.max_position_error_m,
                                    x + c.max_position_error_m))
        if not (self._was_saturated or self._integral_frozen):
            self._integral_m_s += (x - self._x_ref) * dt
            k_z, k_d = g.pitch_gain[4], g.pitch_gain[1]
            bound = abs(k_d * c.max_integral_lean_rad / k_z) if k_z != 0 else 0.0
            self._integral_m_s = float(np.clip(self._integral_m_s, -bound, bound))
        self._yaw_ref = float(np.clip(self._yaw_ref, yaw - c.max_yaw_error_rad,
                                      yaw + c.max_yaw_error_rad))

        torque_ff, lean_ff = acceleration_feedforward(p, acceleration_ref)
        torque_load, lean_load = self.load_feedforward(p)
        torque_ff += torque_load
        lean_ff += lean_load
        error = np.array([x - self._x_ref, lean - lean_ff, speed - self._speed_ref, pitch_rate,
                          self._integral_m_s])
        total = torque_ff - float(g.pitch_gain @ error)
        differential = -float(g.yaw_gain @ np.array([yaw - self._yaw_ref,
                                                     turn_rate - self._turn_ref]))
        torques, currents, saturated = self._currents(total, differential, wheel_rates)
        limit = c.max_wheel_current_a
        currents = np.clip(currents, -limit, limit)  # rounding of the saturated branches
        self._was_saturated = saturated
        self._last_torque_nm = float(np.sum(torques))
        return BalanceOutput(currents, torques, pitch, pitch_rate, p.equilibrium_pitch_rad,
                             estimate.gyro_bias_rad_s, speed, turn_rate, self._speed_ref,
                             self._turn_ref, x - self._x_ref, False, saturated,
                             self._leaning_s >= c.leaning_time_s, load.force_n, load.moment_nm)

    def _current_for(self, torques_nm: np.ndarray, wheel_rates: np.ndarray) -> np.ndarray:
        """Currents [A] for wheel torques: eq. 2.1 where the motor drives, 2.2 where it is
        back-driven, blended linearly across +-blend_velocity_rad_s."""
        k, eta = self._torque_per_amp_nm, self._efficiency
        driving = torques_nm / (k * eta)
        backdriven = torques_nm * eta / k
        # w = 1: fully driving (torque along the motion), 0: fully back-driven.
        w = np.clip(0.5 + 0.5 * np.sign(torques_nm) * wheel_rates
                    / self.config.blend_velocity_rad_s, 0.0, 1.0)
        return w * driving + (1 - w) * backdriven

    def _currents(self, total_nm: float, differential_nm: float, wheel_rates: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, bool]:
        limit = self.config.max_wheel_current_a
        torques = np.array([total_nm - differential_nm, total_nm + differential_nm]) / 2
        currents = self._current_for(torques, wheel_rates)
        if np.max(np.abs(currents)) <= limit:
            return torques, currents, False
        # Pitch first: shrink the differential part, then scale what remains.
        common = np.array([total_nm, total_nm]) / 2
        common_currents = self._current_for(common, wheel_rates)
        peak = np.max(np.abs(common_currents))
        if peak >= limit:
            scale = limit / peak
            return common * scale, common_currents * scale, True
        low, high = 0.0, 1.0
        for _ in range(20):  # bisection on the share of the differential torque kept
            mid = 0.5 * (low + high)
            trial = common + np.array([-differential_nm, differential_nm]) / 2 * mid
            if np.max(np.abs(self._current_for(trial, wheel_rates))) <= limit:
                low = mid
            else:
                high = mid
        torques = common + np.array([-differential_nm, differential_nm]) / 2 * low
        return torques, self._current_for(torques, wheel_rates), True


def _vector(values, n: int, what: str) -> np.ndarray:
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise BalanceControllerError(f"{what}: not numbers") from exc
    if array.shape != (n,):
        raise BalanceControllerError(f"{what}: expected {n} values, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise BalanceControllerError(f"{what}: NaN/Inf rejected")
    return array
