"""Gravity in base axes from the chassis IMU, for the estimators and controllers of a tilting base.

`ImuGravity` passes each IMU sample to a `TiltEstimator` and looks after the sample stream: a
repeated stamp is skipped, a stamp earlier than the last one (a simulator reset) restarts
the filter. It reports the tilt of every sample, and gravity in base axes [m/s^2] only when
the tilt has moved by more than `update_rad` [rad] since gravity was last reported (starting
from level), so a model's gravity is re-evaluated only when that matters. ROS-free; SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubot5_force.gravity_frame import gravity_in_base_m_s2
from ubot5_force.tilt_estimator import TiltEstimator


@dataclass(frozen=True)
class ImuGravityUpdate:
    """The tilt [rad] at the sample's stamp [s]; gravity in base axes [m/s^2] when it moved by
    more than the update threshold, else None."""

    stamp_s: float
    roll_rad: float
    pitch_rad: float
    gravity_base_m_s2: np.ndarray | None


class ImuGravity:
    """Call `update()` once per IMU sample."""

    def __init__(self, estimator: TiltEstimator, update_rad: float):
        if not (math.isfinite(update_rad) and update_rad >= 0):
            raise ValueError("update_rad must be a finite angle >= 0 [rad]")
        self.estimator = estimator
        self.update_rad = float(update_rad)
        self.reset()

    def reset(self) -> None:
        """Forget the filter state and the stamps; gravity is taken as level again."""
        self.estimator.reset()
        self._stamp_s: float | None = None
        self._reported_tilt = (0.0, 0.0)

    def update(self, stamp_s: float, gyro_rad_s, accel_m_s2,
               mean_wheel_rate_rad_s: float | None = None) -> ImuGravityUpdate | None:
        """One sample: stamp [s], gyro (3) [rad/s], accelerometer (3) [m/s^2] in base axes,
        the wheels' mean rate [rad/s] if known. None for a repeated stamp. Raises
        `TiltEstimatorError` on a bad sample (the state is left as it was)."""
        dt = None if self._stamp_s is None else stamp_s - self._stamp_s
        if dt is not None and dt <= 0.0:
            if dt == 0.0:
                return None
            self.reset()
            dt = None
        estimate = self.estimator.update(gyro_rad_s, accel_m_s2, dt,
                                         mean_wheel_rate_rad_s=mean_wheel_rate_rad_s)
        self._stamp_s = float(stamp_s)
        roll, pitch = estimate.roll_rad, estimate.pitch_rad
        gravity = None
        if max(abs(roll - self._reported_tilt[0]),
               abs(pitch - self._reported_tilt[1])) > self.update_rad:
            gravity = gravity_in_base_m_s2(roll, pitch)
            self._reported_tilt = (roll, pitch)
        return ImuGravityUpdate(float(stamp_s), roll, pitch, gravity)
