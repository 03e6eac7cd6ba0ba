"""Body pitch from the chassis IMU: a complementary filter that also estimates the gyro bias.

The gyroscope's pitch rate (about the IMU's y axis) is integrated; the accelerometer's
gravity direction corrects it slowly (gain `correction_gain_1_s`, i.e. a time constant of its
inverse) and an integral term learns the gyro bias (`bias_gain_1_s2`). The accelerometer also
feels the base's own acceleration; the caller passes the forward acceleration of the IMU point
it knows (from the wheel encoders), which is removed before the gravity direction is taken.

Pitch is positive leaning forward (rotation about +y, REP 103); at rest and level the
accelerometer reads +g on z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


class PitchEstimatorError(ValueError):
    """Bad input: NaN/Inf or a non-positive time step."""


@dataclass(frozen=True)
class PitchEstimate:
    pitch_rad: float
    pitch_rate_rad_s: float  # gyro rate minus the estimated bias
    gyro_bias_rad_s: float


class PitchEstimator:
    def __init__(self, correction_gain_1_s: float = 2.0, bias_gain_1_s2: float = 0.5):
        if not (correction_gain_1_s > 0 and bias_gain_1_s2 >= 0):
            raise PitchEstimatorError("correction gain must be > 0 and bias gain >= 0")
        self.correction_gain_1_s = correction_gain_1_s
        self.bias_gain_1_s2 = bias_gain_1_s2
        self.reset()

    def reset(self) -> None:
        self.pitch_rad: float | None = None
        self.gyro_bias_rad_s = 0.0
        self.pitch_rate_rad_s = 0.0

    @staticmethod
    def accelerometer_pitch_rad(accel_x_m_s2: float, accel_z_m_s2: float,
                                forward_acceleration_m_s2: float = 0.0,
                                pitch_guess_rad: float = 0.0) -> float:
        """Pitch [rad] from the specific force (IMU x, z) once the known forward acceleration
        [m/s^2] of the IMU point (world horizontal) is taken out."""
        c, s = math.cos(pitch_guess_rad), math.sin(pitch_guess_rad)
        gravity_x = accel_x_m_s2 - c * forward_acceleration_m_s2
        gravity_z = accel_z_m_s2 - s * forward_acceleration_m_s2
        return math.atan2(-gravity_x, gravity_z)

    def update(self, gyro_y_rad_s: float, accel_x_m_s2: float, accel_z_m_s2: float, dt_s: float,
               forward_acceleration_m_s2: float = 0.0) -> PitchEstimate:
        values = (gyro_y_rad_s, accel_x_m_s2, accel_z_m_s2, dt_s, forward_acceleration_m_s2)
        if not all(math.isfinite(v) for v in values):
            raise PitchEstimatorError("NaN/Inf in the IMU sample")
        if dt_s <= 0:
            raise PitchEstimatorError(f"time step must be > 0, got {dt_s}")
        guess = 0.0 if self.pitch_rad is None else self.pitch_rad
        measured = self.accelerometer_pitch_rad(accel_x_m_s2, accel_z_m_s2,
                                                forward_acceleration_m_s2, guess)
        if self.pitch_rad is None:
            self.pitch_rad = measured
        error = measured - self.pitch_rad
        self.gyro_bias_rad_s -= self.bias_gain_1_s2 * error * dt_s
        self.pitch_rate_rad_s = gyro_y_rad_s - self.gyro_bias_rad_s
        self.pitch_rad += dt_s * (self.pitch_rate_rad_s + self.correction_gain_1_s * error)
        return PitchEstimate(self.pitch_rad, self.pitch_rate_rad_s, self.gyro_bias_rad_s)
