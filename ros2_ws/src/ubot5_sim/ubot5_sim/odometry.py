"""Differential-drive odometry from wheel encoder angles (what the robot's own software sees)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Pose2D:
    """Planar pose in the odometry frame: position [m], heading [rad]."""

    x_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = 0.0


class DiffDriveOdometry:
    """Integrates wheel angle increments into a planar pose and body twist."""

    def __init__(self, wheel_radius_m: float, wheel_separation_m: float):
        if wheel_radius_m <= 0 or wheel_separation_m <= 0:
            raise ValueError("wheel radius and separation must be positive")
        self.wheel_radius_m = wheel_radius_m
        self.wheel_separation_m = wheel_separation_m
        self.pose = Pose2D()
        self.linear_velocity_m_s = 0.0
        self.angular_velocity_rad_s = 0.0
        self._last: tuple[float, float] | None = None

    def reset(self) -> None:
        self.pose = Pose2D()
        self.linear_velocity_m_s = self.angular_velocity_rad_s = 0.0
        self._last = None

    def update(self, left_angle_rad: float, right_angle_rad: float, dt_s: float) -> Pose2D:
        """New encoder angles after `dt_s` [s]; returns the updated pose."""
        if self._last is None:
            self._last = (left_angle_rad, right_angle_rad)
            return self.pose
        d_left = (left_angle_rad - self._last[0]) * self.wheel_radius_m
        d_right = (right_angle_rad - self._last[1]) * self.wheel_radius_m
        self._last = (left_angle_rad, right_angle_rad)
        distance = (d_left + d_right) / 2
        turn = (d_right - d_left) / self.wheel_separation_m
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
        """Left and right wheel velocities [rad/s] for a body twist."""
        half = self.wheel_separation_m / 2
        return ((linear_m_s - angular_rad_s * half) / self.wheel_radius_m,
                (linear_m_s + angular_rad_s * half) / self.wheel_radius_m)
