"""Self-placement of a wheeled robot before a grasp, from its own sensing, ROS-free.

A balancing robot stands well clear of the object's support, probes once, and from that
probe's contacts (the object's centre) drives in or out by wheel odometry until the
estimated centre lies at a comfortable reach ahead of the shoulders; the grasp then starts
from there, its goal's centre corrected by the odometry (the grasp works in a level frame
fixed to the floor by `WheelOdometry`). Positions [m], angles [rad], speeds [m/s], times [s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class PlacementError(ValueError):
    """Bad settings or input (NaN, wrong shapes, an implausible probe fit)."""


@dataclass(frozen=True)
class PlacementSettings:
    # Where the object's centre should end up: this far ahead of the axle, level
    # (gravity-aligned; the shoulders are above the axle when upright) [m].
    target_ahead_m: float = 0.25
    # Within this of the target after the probe the robot does not move [m].
    tolerance_m: float = 0.01
    max_drive_m: float = 0.15  # never drive farther than this on one probe's estimate
    max_speed_m_s: float = 0.04
    position_gain_1_s: float = 1.0  # commanded speed = this x the distance still to go
    arrive_tolerance_m: float = 0.004
    settle_s: float = 1.0  # at the target for this long: arrived
    timeout_s: float = 12.0
    # The first probe's contacts (end-effector centres) this far apart in y, or it is not
    # used [m].
    min_contact_gap_m: float = 0.09
    max_contact_gap_m: float = 0.6

    def __post_init__(self):
        for name in ("target_ahead_m", "tolerance_m", "max_drive_m", "max_speed_m_s",
                     "position_gain_1_s", "arrive_tolerance_m", "timeout_s",
                     "min_contact_gap_m", "max_contact_gap_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise PlacementError(f"{name} must be finite and > 0, got {value!r}")
        if not (math.isfinite(self.settle_s) and self.settle_s >= 0):
            raise PlacementError(f"settle_s must be finite and >= 0, got {self.settle_s!r}")
        if self.min_contact_gap_m >= self.max_contact_gap_m:
            raise PlacementError("min_contact_gap_m must be below max_contact_gap_m")


def _finite(values, shape, what: str) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != shape or not np.isfinite(array).all():
        raise PlacementError(f"{what}: expected {shape} finite values")
    return array


def center_from_lateral_probe(left_m, right_m, settings: PlacementSettings) -> np.ndarray:
    """The object's axis (x, y) [m] from the first probe of a grasp, whose arms closed in
    from either side along y: its contacts, the end-effector centres where the tangential
    pushes left them (left, right; 3 each, any one frame), settle about the minimum-energy
    points of the springs pulling along -+y, i.e. at the object's widest section, whose x is
    the axis's; their mean is the estimate. The chord and force normals of one probe are not
    used: on a rocking base they came out up to 45 deg off. Raises PlacementError when the
    contacts are not left and right of each other by a plausible gap."""
    left = _finite(left_m, (3,), "left contact")
    right = _finite(right_m, (3,), "right contact")
    gap = float(left[1] - right[1])
    if not settings.min_contact_gap_m <= gap <= settings.max_contact_gap_m:
        raise PlacementError(f"contacts {gap:.3f} m apart in y, outside "
                             f"[{settings.min_contact_gap_m}, {settings.max_contact_gap_m}] m")
    return 0.5 * (left[:2] + right[:2])


def drive_distance_m(center_level_m, settings: PlacementSettings) -> float:
    """How far to drive forward [m] (negative: back) to bring the object's centre, now at
    `center_level_m` (level frame at the axle), to `target_ahead_m` ahead of the axle;
    0 within `tolerance_m`; clipped to +-`max_drive_m`."""
    center = _finite(center_level_m, (3,), "centre")
    distance = float(center[0]) - settings.target_ahead_m
    if abs(distance) <= settings.tolerance_m:
        return 0.0
    return float(np.clip(distance, -settings.max_drive_m, settings.max_drive_m))


class WheelOdometry:
    """The axle's planar pose from the wheel encoders (angles relative to the body) and the
    estimated body pitch: travel = r (mean wheel angle + pitch), yaw = r (right - left) / s."""

    def __init__(self, wheel_radius_m: float, wheel_separation_m: float):
        if not (wheel_radius_m > 0 and wheel_separation_m > 0):
            raise PlacementError("wheel radius and separation must be > 0")
        self.radius_m = float(wheel_radius_m)
        self.separation_m = float(wheel_separation_m)
        self._last = None  # (travel, yaw)
        self._yaw0 = None
        self.x_m = 0.0
        self.y_m = 0.0
        self.yaw_rad = 0.0

    def update(self, wheel_angles_rad, pitch_rad: float) -> None:
        """One encoder sample (left, right) [rad] with the body pitch estimate [rad]."""
        angles = _finite(wheel_angles_rad, (2,), "wheel angles")
        if not math.isfinite(pitch_rad):
            raise PlacementError("pitch: NaN/Inf rejected")
        travel = self.radius_m * (float(angles.mean()) + pitch_rad)
        yaw = self.radius_m * float(angles[1] - angles[0]) / self.separation_m
        if self._last is not None:
            step = travel - self._last[0]
            heading = 0.5 * (yaw + self._last[1])
            self.x_m += step * math.cos(heading)
            self.y_m += step * math.sin(heading)
        self._last = (travel, yaw)
        self.yaw_rad = yaw

    def pose(self) -> tuple[float, float, float]:
        """(x [m], y [m], yaw [rad]) since the first sample, in that sample's heading."""
        return self.x_m, self.y_m, self.yaw_rad - (0.0 if self._yaw0 is None else self._yaw0)

    def mark(self) -> None:
        """Take the present pose as the origin of `pose()`."""
        self.x_m = self.y_m = 0.0
        self._yaw0 = self.yaw_rad


class OdometryDrive:
    """Drive a distance along the heading by odometry: `speed(travelled)` gives the twist's
    linear speed [m/s]; `done` once within `arrive_tolerance_m` for `settle_s`."""

    def __init__(self, distance_m: float, t_s: float, settings: PlacementSettings):
        if not math.isfinite(distance_m):
            raise PlacementError("distance: NaN/Inf rejected")
        self.distance_m = float(distance_m)
        self.settings = settings
        self._t0 = t_s
        self._arrived_since = None
        self.done = False
        self.timed_out = False

    def speed(self, t_s: float, travelled_m: float) -> float:
        s = self.settings
        remaining = self.distance_m - travelled_m
        if abs(remaining) <= s.arrive_tolerance_m:
            if self._arrived_since is None:
                self._arrived_since = t_s
            if t_s - self._arrived_since >= s.settle_s:
                self.done = True
        else:
            self._arrived_since = None
        if t_s - self._t0 > s.timeout_s:
            self.done = self.timed_out = True
        if self.done:
            return 0.0
        return float(np.clip(s.position_gain_1_s * remaining, -s.max_speed_m_s,
                             s.max_speed_m_s))
