"""Differential-drive odometry from wheel encoder angles (what the robot's own software sees).

With an `OdometryDrift`, the odometry drifts as a real robot's does: the software's wheel
radii and track width differ from the real ones (tyre wear, contact patch: drawn per robot
from the seed), and every wheel increment carries random slip whose standard deviation grows
with the square root of the distance rolled (defaults: a calibrated robot on a smooth floor,
0.05 % radius, 0.5 % track width, 2 mm per sqrt(m)). Slip that the physics itself produces
(a wheel spinning against a wall) shows up in
the encoders on top of that. Without one (the default) the odometry is exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class Pose2D:
    """Planar pose in the odometry frame: position [m], heading [rad]."""

    x_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = 0.0


@dataclass(frozen=True)
class OdometryDrift:
    """Standard deviations of the odometry errors (relative, or [m / sqrt(m)])."""

    wheel_radius_error: float = 0.0005
    track_width_error: float = 0.005
    slip_noise_m_per_sqrt_m: float = 0.002

    def __post_init__(self):
        values = (self.wheel_radius_error, self.track_width_error, self.slip_noise_m_per_sqrt_m)
        if not all(math.isfinite(v) and 0.0 <= v < 0.2 for v in values):
            raise ValueError("odometry drift deviations must be within [0, 0.2)")


class DiffDriveOdometry:
    """Integrates wheel angle increments into a planar pose and body twist."""

    def __init__(self, wheel_radius_m: float, wheel_separation_m: float,
                 drift: OdometryDrift | None = None, seed: int = 0):
        if wheel_radius_m <= 0 or wheel_separation_m <= 0:
            raise ValueError("wheel radius and separation must be positive")
        self.wheel_radius_m = wheel_radius_m
        self.wheel_separation_m = wheel_separation_m
        self.drift = drift
        self.pose = Pose2D()
        self.linear_velocity_m_s = 0.0
        self.angular_velocity_rad_s = 0.0
        self._last: tuple[float, float] | None = None
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        """Pose back to the origin; a new `seed` draws new drift errors (a different robot)."""
        self.pose = Pose2D()
        self.linear_velocity_m_s = self.angular_velocity_rad_s = 0.0
        self._last = None
        if seed is not None:
            self._draw(seed)

    def _draw(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed + 7_000_001)
        if self.drift is None:
            self.radius_scale = (1.0, 1.0)
            self.track_scale = 1.0
            return
        errors = self._rng.normal(0.0, 1.0, 3)
        self.radius_scale = (1.0 + self.drift.wheel_radius_error * errors[0],
                             1.0 + self.drift.wheel_radius_error * errors[1])
        self.track_scale = 1.0 + self.drift.track_width_error * errors[2]

    def update(self, left_angle_rad: float, right_angle_rad: float, dt_s: float) -> Pose2D:
        """New encoder angles after `dt_s` [s]; returns the updated pose."""
        if self._last is None:
            self._last = (left_angle_rad, right_angle_rad)
            return self.pose
        d_left = (left_angle_rad - self._last[0]) * self.wheel_radius_m * self.radius_scale[0]
        d_right = (right_angle_rad - self._last[1]) * self.wheel_radius_m * self.radius_scale[1]
        self._last = (left_angle_rad, right_angle_rad)
        if self.drift is not None and self.drift.slip_noise_m_per_sqrt_m > 0:
            sigma = self.drift.slip_noise_m_per_sqrt_m
            noise = self._rng.normal(0.0, 1.0, 2)
            d_left += sigma * math.sqrt(abs(d_left)) * noise[0]
            d_right += sigma * math.sqrt(abs(d_right)) * noise[1]
        distance = (d_left + d_right) / 2
        turn = (d_right - d_left) / (self.wheel_separation_m * self.track_scale)
        mid_yaw = self.pose.yaw_rad + turn / 2
        self.pose.x_m += distance * math.cos(mid_yaw)
        self.pose.y_m += distance * math.sin(mid_yaw)
        self.pose.yaw_rad = math.atan2(math.sin(self.pose.yaw_rad + turn),
                                       math.cos(self.pose.yaw_rad + turn))
        if dt_s > 0:
            self.linear_velocity_m_s = distance / dt_s
            self.angular_velocity_rad_s = turn / dt_s
        return self.pose

    def wheel_velocities_for(self, linear_m_s: float, angular_rad_s: float) -> tuple[float, float]:
        """Left and right wheel velocities [rad/s] for a body twist (nominal geometry)."""
        half = self.wheel_separation_m / 2
        return ((linear_m_s - angular_rad_s * half) / self.wheel_radius_m,
                (linear_m_s + angular_rad_s * half) / self.wheel_radius_m)
