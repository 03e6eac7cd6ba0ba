"""The on-board motor servo (the robot's FPGA, 2 kHz): joint references in, motor currents out.

Per joint one of three modes: position (PD on the position error, no integral term, so the
motor torque is proportional to the position error as the thesis's stiction routine assumes),
velocity (PI on the velocity error) or current (the reference passes through). Every output
is limited to the joint's current limit and the H-bridge's continuous rating. Gains per joint
kind come from `config/servo_gains.yaml`.
"""

from __future__ import annotations

import enum
from pathlib import Path

import numpy as np
from ubot5_description.actuators import ActuatorTable
from ubot5_description.joint_kinds import joint_kind

from ubot5_sim.config_files import read_config_mapping

GAINS_FILE = "servo_gains.yaml"
GAIN_KEYS = ("position_kp_a_per_rad", "position_kd_a_s_per_rad", "velocity_kp_a_s_per_rad",
             "velocity_ki_a_per_rad", "current_limit_a")


class ServoMode(enum.IntEnum):
    POSITION = 0
    VELOCITY = 1
    CURRENT = 2


class ServoCommandError(ValueError):
    """A servo reference or joint selection the servo rejects (NaN/Inf, bad indices, ...)."""


class ServoGainsError(ValueError):
    """The servo gains are missing a value or hold an invalid one."""


def load_servo_gains(path: Path | str | None = None) -> dict:
    """Read the servo gains (default: `config/servo_gains.yaml` of ubot5_sim)."""
    try:
        return read_config_mapping(GAINS_FILE, path, "servo gains")
    except ValueError as exc:
        raise ServoGainsError(str(exc)) from exc


def _read_only(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view


class MotorServo:
    """The motor servos of all joints, arrays in the actuator table's `joint_names` order.

    Starts in current mode at 0 A (motors idle) until a joint is commanded. Call
    `current_command` once per servo period `period_s` [s].
    """

    def __init__(self, table: ActuatorTable, gains: dict | None = None):
        gains = load_servo_gains() if gains is None else gains
        try:
            rate_hz = float(gains["servo_rate_hz"])
            kinds = gains["kinds"]
            per_joint = [kinds[_kind_of(name, kinds)] for name in table.joint_names]
            values = {key: np.array([float(g[key]) for g in per_joint]) for key in GAIN_KEYS}
        except (KeyError, TypeError, ValueError) as exc:
            raise ServoGainsError(f"servo gains: missing or invalid value ({exc})") from exc
        if not rate_hz > 0 or any(np.any(~np.isfinite(v) | (v < 0)) for v in values.values()):
            raise ServoGainsError("servo gains: the rate must be > 0 and gains and limits "
                                  "finite and >= 0")
        self.joint_names = tuple(table.joint_names)
        self.period_s = 1.0 / rate_hz
        n = len(self.joint_names)
        self.position_kp_a_per_rad = _read_only(values["position_kp_a_per_rad"])
        self.position_kd_a_s_per_rad = _read_only(values["position_kd_a_s_per_rad"])
        self.velocity_kp_a_s_per_rad = _read_only(values["velocity_kp_a_s_per_rad"])
        self.velocity_ki_a_per_rad = _read_only(values["velocity_ki_a_per_rad"])
        limit = np.minimum(values["current_limit_a"], table.hbridge_continuous_current_a)
        self.current_limit_a = _read_only(limit)
        self._negative_limit_a = -limit
        with np.errstate(divide="ignore"):
            bound = np.where(values["velocity_ki_a_per_rad"] > 0,
                             limit / values["velocity_ki_a_per_rad"], np.inf)
        self._integral_bound_rad = bound  # anti-windup: ki * integral within the current limit
        self._negative_integral_bound_rad = -bound

        self._mode = np.full(n, int(ServoMode.CURRENT))
        self._position_ref_rad = np.zeros(n)
        self._velocity_ref_rad_s = np.zeros(n)
        self._current_ref_a = np.zeros(n)
        self._integral_rad = np.zeros(n)  # integrated velocity error of velocity-mode joints
        self._command_a = np.zeros(n)
        self._position_error = np.empty(n)
        self._velocity_error = np.empty(n)
        self._refresh_mode_gains()

    # State, read-only: change it through the set_* methods -----------------------------------
    @property
    def mode(self) -> np.ndarray:
        """Servo mode of each joint (ServoMode values)."""
        return _read_only(self._mode)

    @property
    def position_ref_rad(self) -> np.ndarray:
        """Position references [rad] (used in position mode)."""
        return _read_only(self._position_ref_rad)

    @property
    def velocity_ref_rad_s(self) -> np.ndarray:
        """Velocity references [rad/s] (velocity mode; the feedforward in position mode)."""
        return _read_only(self._velocity_ref_rad_s)

    @property
    def current_ref_a(self) -> np.ndarray:
        """Current references [A] (used in current mode)."""
        return _read_only(self._current_ref_a)

    # Commands --------------------------------------------------------------------------------
    def validate_indices(self, indices) -> np.ndarray:
        """Joint indices as an int array; ServoCommandError unless distinct and in range."""
        idx = np.atleast_1d(np.asarray(indices))
        if idx.ndim != 1 or (idx.size and not np.issubdtype(idx.dtype, np.integer)):
            raise ServoCommandError(f"joint indices must be integers, got {indices!r}")
        idx = idx.astype(np.intp)
        n = len(self.joint_names)
        if np.any((idx < 0) | (idx >= n)):
            raise ServoCommandError(f"joint indices {idx.tolist()} outside 0..{n - 1}")
        if len(np.unique(idx)) != len(idx):
            raise ServoCommandError(f"joint indices {idx.tolist()} repeated")
        return idx

    def _finite(self, what: str, values, idx: np.ndarray) -> np.ndarray:
        try:
            array = np.broadcast_to(np.asarray(values, dtype=float), idx.shape)
        except (TypeError, ValueError) as exc:
            raise ServoCommandError(
                f"{what}: expected {len(idx)} numbers for joints {idx.tolist()}, got {values!r}"
            ) from exc
        bad = ~np.isfinite(array)
        if np.any(bad):
            names = [f"{self.joint_names[i]}={v}"
                     for i, v in zip(idx[bad], array[bad], strict=True)]
            raise ServoCommandError(f"{what}: NaN/Inf rejected for {', '.join(names)}")
        return array

    def set_position(self, indices, positions_rad, velocities_rad_s=None) -> None:
        """Position mode: PD to `positions_rad` [rad], velocity feedforward `velocities_rad_s`
        [rad/s] (default 0). Limits are the caller's job."""
        idx = self.validate_indices(indices)
        positions = self._finite("position reference [rad]", positions_rad, idx)
        velocities = (np.zeros(len(idx)) if velocities_rad_s is None else
                      self._finite("velocity feedforward [rad/s]", velocities_rad_s, idx))
        self._position_ref_rad[idx] = positions
        self._velocity_ref_rad_s[idx] = velocities
        self._switch(idx, ServoMode.POSITION)

    def hold(self, indices, positions_rad) -> None:
        """Position mode at rest at `positions_rad` [rad]."""
        self.set_position(indices, positions_rad)

    def set_velocity(self, indices, velocities_rad_s) -> None:
        """Velocity mode: PI to `velocities_rad_s` [rad/s]. Joints entering velocity mode start
        their integral at the current they drew, so a loaded joint does not sag."""
        idx = self.validate_indices(indices)
        velocities = self._finite("velocity reference [rad/s]", velocities_rad_s, idx)
        entering = idx[self._mode[idx] != ServoMode.VELOCITY]
        ki = self.velocity_ki_a_per_rad[entering]
        integral = np.divide(self._command_a[entering], ki, out=np.zeros(len(entering)),
                             where=ki > 0)
        self._integral_rad[entering] = np.clip(integral,
                                               self._negative_integral_bound_rad[entering],
                                               self._integral_bound_rad[entering])
        self._velocity_ref_rad_s[idx] = velocities
        self._switch(idx, ServoMode.VELOCITY)

    def set_current(self, indices, currents_a) -> None:
        """Current mode: motor currents `currents_a` [A] (limited to `current_limit_a`)."""
        idx = self.validate_indices(indices)
        currents = self._finite("current reference [A]", currents_a, idx)
        self._current_ref_a[idx] = currents
        self._velocity_ref_rad_s[idx] = 0.0
        self._switch(idx, ServoMode.CURRENT)

    def _switch(self, idx: np.ndarray, mode: ServoMode) -> None:
        self._mode[idx] = int(mode)
        if mode != ServoMode.VELOCITY:
            self._integral_rad[idx] = 0.0
        self._refresh_mode_gains()

    def _refresh_mode_gains(self) -> None:
        """Per-joint gains of the one control law that covers all three modes."""
        position = self._mode == ServoMode.POSITION
        velocity = self._mode == ServoMode.VELOCITY
        current = self._mode == ServoMode.CURRENT
        self._kp_a_per_rad = np.where(position, self.position_kp_a_per_rad, 0.0)
        self._kd_a_s_per_rad = np.where(position, self.position_kd_a_s_per_rad,
                                        np.where(velocity, self.velocity_kp_a_s_per_rad, 0.0))
        self._ki_a_per_rad = np.where(velocity, self.velocity_ki_a_per_rad, 0.0)
        self._integration_dt_s = np.where(velocity, self.period_s, 0.0)
        self._feedforward_a = np.where(current, self._current_ref_a, 0.0)
        self._integrating = bool(np.any(self._ki_a_per_rad > 0))
        self._any_current_mode = bool(np.any(current))

    # The servo period ------------------------------------------------------------------------
    def current_command(self, q_rad: np.ndarray, qd_rad_s: np.ndarray) -> np.ndarray:
        """Motor currents [A] for the measured positions [rad] and velocities [rad/s].

        I = kp (q_ref - q) + kd (qd_ref - qd) + ki * integral(qd_ref - qd) + I_ref, with each
        term's gain zero outside its mode, limited to +-current_limit_a. Advances the velocity
        integrals by one servo period. Returns a new array.
        """
        command = self._command_a
        position_error = self._position_error
        velocity_error = self._velocity_error
        np.subtract(self._position_ref_rad, q_rad, out=position_error)
        np.multiply(position_error, self._kp_a_per_rad, out=command)
        np.subtract(self._velocity_ref_rad_s, qd_rad_s, out=velocity_error)
        if self._integrating:
            np.multiply(velocity_error, self._integration_dt_s, out=position_error)
            self._integral_rad += position_error
            np.minimum(self._integral_rad, self._integral_bound_rad, out=self._integral_rad)
            np.maximum(self._integral_rad, self._negative_integral_bound_rad,
                       out=self._integral_rad)
            np.multiply(self._integral_rad, self._ki_a_per_rad, out=position_error)
            command += position_error
        velocity_error *= self._kd_a_s_per_rad
        command += velocity_error
        if self._any_current_mode:
            command += self._feedforward_a
        np.minimum(command, self.current_limit_a, out=command)
        np.maximum(command, self._negative_limit_a, out=command)
        return command.copy()



def _kind_of(joint_name: str, kinds) -> str:
    try:
        return joint_kind(joint_name, kinds)
    except ValueError as exc:
        raise ServoGainsError(str(exc)) from exc
