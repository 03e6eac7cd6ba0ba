"""Localization by touch against the grid's border: a `map` to `odom` translation (REP 105).

The operator gives the grid's extent, and the maze's outer walls stand on its edges, so the
border is the one part of the map known before any bump. A bump on it measures the odometry
error across it: the contact point, taken into the map frame with the current correction,
should lie on the border's inner face (`border_inset_m` inside the grid's edge). The
correction is moved along that border's normal by `gain` times the miss, at most
`max_step_m`; the other axis and the heading are left as they are (one wall cannot say
them). A miss under `min_miss_m` leaves it: the contact point's own error (1-2 cm in the
maze experiment) would only add noise to good odometry.

A bump counts as on the border when its point lies within `match_distance_m` of the inner
face and its normal (from the wall into the end-effector) is within `max_normal_angle_rad`
of the border's inward normal. Maze walls parallel to a border stand a corridor (>= 0.8 m)
away and show it the opposite normal, walls meeting it show a normal along it, so neither
passes both tests while the odometry is off by less than `match_distance_m`.

Poses and points are (x [m], y [m]) or (x [m], y [m], yaw [rad]); map = odom + offset.
With `enabled` false the offset stays zero (map = odom) and bumps are not looked at, so a
user of the frames holds one localizer whether localization is on or not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubot5_planner.bump_obstacles import contact_in_grid_frame
from ubot5_planner.occupancy_grid import GridGeometry


class LocalizerError(ValueError):
    """A localizer setting out of its domain, or a non-finite contact."""


@dataclass(frozen=True)
class BorderLocalizerConfig:
    enabled: bool = True
    border_inset_m: float = 0.025  # the border's inner face inside the grid's edge [m]
    match_distance_m: float = 0.3
    max_normal_angle_rad: float = math.radians(25.0)
    gain: float = 1.0
    max_step_m: float = 0.3
    min_miss_m: float = 0.03

    def __post_init__(self):
        values = (self.border_inset_m, self.match_distance_m, self.max_normal_angle_rad,
                  self.gain, self.max_step_m, self.min_miss_m)
        if not all(math.isfinite(v) for v in values):
            raise LocalizerError("border localizer settings must be finite")
        if self.border_inset_m < 0 or self.match_distance_m <= 0 or self.max_step_m <= 0:
            raise LocalizerError("border_inset_m must be >= 0, match_distance_m and "
                                 "max_step_m > 0")
        if not 0 <= self.min_miss_m < self.match_distance_m:
            raise LocalizerError("min_miss_m must be in [0, match_distance_m)")
        if not 0 < self.max_normal_angle_rad < math.pi / 2:
            raise LocalizerError("max_normal_angle_rad must be in (0, pi/2)")
        if not 0 < self.gain <= 1:
            raise LocalizerError("gain must be in (0, 1]")


@dataclass(frozen=True)
class BorderCorrection:
    """One bump on the border: which one, how far off it was and the step taken [m]."""

    border: str  # "x_min", "x_max", "y_min" or "y_max"
    miss_m: float  # inner face minus the contact point, along the inward normal
    step_m: tuple[float, float]


class BorderLocalizer:
    """Owns the map to odom offset for one grid; `observe` moves it on border bumps."""

    def __init__(self, geometry: GridGeometry, config: BorderLocalizerConfig | None = None):
        self.config = config or BorderLocalizerConfig()
        self.offset_m = np.zeros(2)
        self.corrections: list[BorderCorrection] = []
        self.set_geometry(geometry)

    def set_geometry(self, geometry: GridGeometry) -> None:
        """A new grid extent (its borders); the offset stays."""
        self.geometry = geometry
        g, inset = geometry, self.config.border_inset_m
        # (name, axis, inner face coordinate, inward normal sign along that axis)
        self._borders = (("x_min", 0, g.origin_x_m + inset, 1.0),
                         ("x_max", 0, g.origin_x_m + g.size_x_m - inset, -1.0),
                         ("y_min", 1, g.origin_y_m + inset, 1.0),
                         ("y_max", 1, g.origin_y_m + g.size_y_m - inset, -1.0))

    def reset(self) -> None:
        self.offset_m = np.zeros(2)
        self.corrections.clear()

    def pose_in_map(self, pose_odom):
        """(x, y, yaw) in the map frame from a pose in the odom frame."""
        x, y, yaw = pose_odom
        return (x + self.offset_m[0], y + self.offset_m[1], yaw)

    def points_in_odom(self, points_map_m: np.ndarray) -> np.ndarray:
        """N x 2 points [m] from the map frame into the odom frame."""
        return np.asarray(points_map_m, dtype=float).reshape(-1, 2) - self.offset_m

    def observe_contact(self, contact_point_base_m, contact_normal_base,
                        pose_odom) -> BorderCorrection | None:
        """`observe` of a contact in the base frame (ContactEvent's point [m] and normal)
        sensed at an odometry pose; raises BumpError where the planner could not place it.
        None without a look at the contact when not `enabled`."""
        if not self.config.enabled:
            return None
        point, normal = contact_in_grid_frame(contact_point_base_m, contact_normal_base,
                                              *self.pose_in_map(pose_odom))
        return self.observe(point, normal)

    def observe(self, point_map_m, normal_map) -> BorderCorrection | None:
        """A contact point (x, y) [m] and planar normal in the map frame, as taken with the
        current offset; moves the offset and returns the correction if the contact is on a
        border and misses its face by `min_miss_m` or more, else None (always when not
        `enabled`)."""
        p = np.asarray(point_map_m, dtype=float)
        n = np.asarray(normal_map, dtype=float)
        if p.shape != (2,) or n.shape != (2,) or not (np.isfinite(p).all()
                                                      and np.isfinite(n).all()):
            raise LocalizerError("contact point and normal must be finite 2-vectors")
        norm = float(np.linalg.norm(n))
        if norm == 0:
            raise LocalizerError("contact normal must not be zero")
        n = n / norm
        c = self.config
        if not c.enabled:
            return None
        cos_limit = math.cos(c.max_normal_angle_rad)
        best = None
        for name, axis, face, sign in self._borders:
            miss = sign * (face - p[axis])
            if abs(miss) > c.match_distance_m or sign * n[axis] < cos_limit:
                continue
            if best is None or abs(miss) < abs(best[1]):
                best = (name, miss, axis, sign)
        if best is None:
            return None
        name, miss, axis, sign = best
        if abs(miss) < c.min_miss_m:
            return None
        step = np.zeros(2)
        step[axis] = sign * float(np.clip(c.gain * miss, -c.max_step_m, c.max_step_m))
        self.offset_m = self.offset_m + step
        correction = BorderCorrection(name, float(miss), (float(step[0]), float(step[1])))
        self.corrections.append(correction)
        return correction
