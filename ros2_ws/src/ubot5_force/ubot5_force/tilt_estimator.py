"""Base tilt (roll and pitch) from the chassis IMU: a complementary filter with gyro-bias learning.

The gyroscope's body rates are turned into roll and pitch rates (ZYX Euler kinematics, yaw
unobservable and not needed) and integrated; the accelerometer's gravity direction corrects
them slowly (gain `correction_gain_1_s` [1/s], a time constant of its inverse) and an
integral term learns the x and y gyro biases (`bias_gain_1_s2` [1/s^2]). The accelerometer
also feels the base's own acceleration: the caller may pass the forward (base x, horizontal)
acceleration of the IMU point it knows, e.g. from the wheel encoders, which is removed before
the gravity direction is taken. Or, with `wheel_radius_m` set, it passes the mean wheel
rate [rad/s] (encoder, relative to the body) instead: the axle's speed r (wheel rate + pitch
rate) is differentiated and smoothed (`acceleration_smoothing`, per sample), as the balance
controller does, and the previous sample's acceleration is removed.

Angles follow REP 103: roll about +x, pitch about +y (positive pitch leans forward); at rest
and level the accelerometer reads +g on z. ROS-free; SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


class TiltEstimatorError(ValueError):
    """Bad input: NaN/Inf or a time step outside (0, `max_dt_s`]."""


@dataclass(frozen=True)
class TiltEstimate:
    roll_rad: float
    pitch_rad: float
    gyro_bias_x_rad_s: float
    gyro_bias_y_rad_s: float


def accelerometer_tilt_rad(accel_m_s2, forward_acceleration_m_s2: float = 0.0,
                           pitch_guess_rad: float = 0.0) -> tuple[float, float]:
    """(roll, pitch) [rad] of the gravity direction in a specific force (IMU x, y, z) [m/s^2],
    once the known forward acceleration [m/s^2] of the IMU point is taken out (rotated into
    the body with the pitch guess [rad])."""
    ax, ay, az = (float(v) for v in accel_m_s2)
    c, s = math.cos(pitch_guess_rad), math.sin(pitch_guess_rad)
    gx = ax - c * forward_acceleration_m_s2
    gz = az - s * forward_acceleration_m_s2
    return math.atan2(ay, gz), math.atan2(-gx, math.hypot(ay, gz))


class TiltEstimator:
    """Call `update()` once per IMU sample; `estimate` is None until the first sample."""

    def __init__(self, correction_gain_1_s: float = 2.0, bias_gain_1_s2: float = 0.5,
                 max_dt_s: float = 0.5, wheel_radius_m: float | None = None,
                 acceleration_smoothing: float = 0.1):
        if not (correction_gain_1_s > 0 and bias_gain_1_s2 >= 0 and max_dt_s > 0):
            raise TiltEstimatorError("need correction gain > 0, bias gain >= 0, max dt > 0")
        if wheel_radius_m is not None and not wheel_radius_m > 0:
            raise TiltEstimatorError("wheel radius must be > 0 [m]")
        if not 0 < acceleration_smoothing <= 1:
            raise TiltEstimatorError("acceleration smoothing must be in (0, 1]")
        self.correction_gain_1_s = correction_gain_1_s
        self.bias_gain_1_s2 = bias_gain_1_s2
        self.max_dt_s = max_dt_s
        self.wheel_radius_m = wheel_radius_m
        self.acceleration_smoothing = acceleration_smoothing
        self.reset()

    def reset(self) -> None:
        self.estimate: TiltEstimate | None = None
        self.forward_acceleration_m_s2 = 0.0
        self._last_speed_m_s: float | None = None

    def update(self, gyro_rad_s, accel_m_s2, dt_s: float | None,
               forward_acceleration_m_s2: float | None = None,
               mean_wheel_rate_rad_s: float | None = None) -> TiltEstimate:
        """One sample: gyro (3) [rad/s] and accelerometer (3) [m/s^2] in the IMU (base) axes;
        `dt_s` [s] since the previous sample (None for the first: the accelerometer's tilt
        is taken as it is). A gap longer than `max_dt_s` restarts the filter. The base's
        forward acceleration [m/s^2] if known, else the mean wheel rate [rad/s] (needs
        `wheel_radius_m`), else none is assumed."""
        if mean_wheel_rate_rad_s is not None:
            if self.wheel_radius_m is None:
                raise TiltEstimatorError("wheel rates need wheel_radius_m")
            if not math.isfinite(mean_wheel_rate_rad_s):
                raise TiltEstimatorError("NaN/Inf wheel rate")
        if forward_acceleration_m_s2 is None:
            forward_acceleration_m_s2 = (self.forward_acceleration_m_s2
                                         if mean_wheel_rate_rad_s is not None else 0.0)
        estimate = self._update(gyro_rad_s, accel_m_s2, dt_s, forward_acceleration_m_s2)
        if mean_wheel_rate_rad_s is not None:
            pitch_rate = float(gyro_rad_s[1]) - estimate.gyro_bias_y_rad_s
            speed = self.wheel_radius_m * (mean_wheel_rate_rad_s + pitch_rate)
            if self._last_speed_m_s is not None and dt_s is not None and dt_s <= self.max_dt_s:
                raw = (speed - self._last_speed_m_s) / dt_s
                self.forward_acceleration_m_s2 += self.acceleration_smoothing * (
                    raw - self.forward_acceleration_m_s2)
            self._last_speed_m_s = speed
        return estimate

    def _update(self, gyro_rad_s, accel_m_s2, dt_s: float | None,
                forward_acceleration_m_s2: float) -> TiltEstimate:
        values = [float(v) for v in gyro_rad_s] + [float(v) for v in accel_m_s2]
        if len(values) != 6:
            raise TiltEstimatorError("need 3 gyro and 3 accelerometer values")
        if not all(math.isfinite(v) for v in values) or not math.isfinite(
                forward_acceleration_m_s2):
            raise TiltEstimatorError("NaN/Inf in the IMU sample")
        if dt_s is not None and not (math.isfinite(dt_s) and dt_s > 0):
            raise TiltEstimatorError(f"time step must be > 0, got {dt_s}")
        wx, wy, wz = values[:3]
        last = self.estimate
        if last is None or dt_s is None or dt_s > self.max_dt_s:
            roll, pitch = accelerometer_tilt_rad(values[3:], forward_acceleration_m_s2)
            bias_x, bias_y = (0.0, 0.0) if last is None else (last.gyro_bias_x_rad_s,
                                                              last.gyro_bias_y_rad_s)
            self.estimate = TiltEstimate(roll, pitch, bias_x, bias_y)
            return self.estimate
        roll_m, pitch_m = accelerometer_tilt_rad(values[3:], forward_acceleration_m_s2,
                                                 last.pitch_rad)
        error_roll, error_pitch = roll_m - last.roll_rad, pitch_m - last.pitch_rad
        bias_x = last.gyro_bias_x_rad_s - self.bias_gain_1_s2 * error_roll * dt_s
        bias_y = last.gyro_bias_y_rad_s - self.bias_gain_1_s2 * error_pitch * dt_s
        wx, wy = wx - bias_x, wy - bias_y
        sr, cr = math.sin(last.roll_rad), math.cos(last.roll_rad)
        tp = math.tan(last.pitch_rad)
        roll_rate = wx + (sr * wy + cr * wz) * tp
        pitch_rate = cr * wy - sr * wz
        k = self.correction_gain_1_s
        self.estimate = TiltEstimate(last.roll_rad + dt_s * (roll_rate + k * error_roll),
                                     last.pitch_rad + dt_s * (pitch_rate + k * error_pitch),
                                     bias_x, bias_y)
        return self.estimate
