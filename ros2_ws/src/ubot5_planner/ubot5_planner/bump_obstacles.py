"""Obstacles from bumps (thesis 5.2): an ellipse per contact, minor axis along the contact
normal, major axis tangential, dilated for the robot's footprint so the robot plans as a
point.

The sensed surface patch is a segment of half-length `patch_half_length_m` through the
contact point, tangential to the surface. Dilating it by the footprint radius r gives a
stadium; the planner inserts the ellipse with the same extent: semi-major a =
patch_half_length + r along the tangent, semi-minor b = r along the normal, centred at the
contact point. Successive bumps along a straight wall, contact points d apart, leave a
covered band at least `clearance` thick (measured from the wall towards the robot) as long as
b sqrt(1 - (d / 2a)^2) >= clearance, i.e. d <= max_spacing_m(clearance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubot5_planner.occupancy_grid import GridGeometry


class BumpError(ValueError):
    """A contact the planner cannot insert (non-finite, zero normal, ...)."""


@dataclass(frozen=True)
class EllipseSizing:
    """Footprint radius r [m] (body half-width plus margin) and sensed patch half-length [m]."""

    footprint_radius_m: float = 0.27
    patch_half_length_m: float = 0.25

    def __post_init__(self):
        if not (self.footprint_radius_m > 0 and self.patch_half_length_m >= 0
                and math.isfinite(self.footprint_radius_m + self.patch_half_length_m)):
            raise BumpError("footprint radius must be > 0 and patch half-length >= 0")

    @property
    def semi_major_m(self) -> float:
        return self.patch_half_length_m + self.footprint_radius_m

    @property
    def semi_minor_m(self) -> float:
        return self.footprint_radius_m

    def max_spacing_m(self, clearance_m: float) -> float:
        """Largest distance between successive contact points along a straight wall for which
        the union of the ellipses stays at least `clearance_m` thick [m]."""
        b = self.semi_minor_m
        if not 0 <= clearance_m < b:
            return 0.0
        return 2.0 * self.semi_major_m * math.sqrt(1.0 - (clearance_m / b) ** 2)


def ellipse_mask(geometry: GridGeometry, centre_m, normal, sizing: EllipseSizing) -> np.ndarray:
    """Cells whose centre lies inside the ellipse at `centre_m` (x, y) [m] with its minor axis
    along the planar `normal` (x, y; any length > 0)."""
    cx, cy = (float(v) for v in centre_m)
    nxv, nyv = (float(v) for v in normal)
    norm = math.hypot(nxv, nyv)
    if not (math.isfinite(cx) and math.isfinite(cy) and math.isfinite(norm)) or norm < 1e-6:
        raise BumpError("contact point and normal must be finite, the normal not vertical")
    nxv, nyv = nxv / norm, nyv / norm
    a, b = sizing.semi_major_m, sizing.semi_minor_m
    res = geometry.resolution_m
    xs, ys = geometry.cell_centres()
    c0 = max(int(math.floor((cx - a - geometry.origin_x_m) / res)) - 1, 0)
    c1 = min(int(math.ceil((cx + a - geometry.origin_x_m) / res)) + 1, geometry.nx)
    r0 = max(int(math.floor((cy - a - geometry.origin_y_m) / res)) - 1, 0)
    r1 = min(int(math.ceil((cy + a - geometry.origin_y_m) / res)) + 1, geometry.ny)
    mask = np.zeros(geometry.shape, dtype=bool)
    if c0 >= c1 or r0 >= r1:
        return mask
    dx = xs[c0:c1][None, :] - cx
    dy = ys[r0:r1][:, None] - cy
    along_normal = dx * nxv + dy * nyv
    along_tangent = -dx * nyv + dy * nxv
    mask[r0:r1, c0:c1] = (along_normal / b) ** 2 + (along_tangent / a) ** 2 <= 1.0
    return mask


def contact_in_grid_frame(contact_point_base_m, contact_normal_base, robot_x_m: float,
                          robot_y_m: float, robot_yaw_rad: float):
    """Contact point (x, y) [m] and planar normal (x, y) in the grid frame, from a contact in
    the robot's base frame and the robot's pose (odometry) in the grid frame."""
    p = np.asarray(contact_point_base_m, dtype=float)
    n = np.asarray(contact_normal_base, dtype=float)
    if p.shape != (3,) or n.shape != (3,) or not (np.isfinite(p).all() and np.isfinite(n).all()):
        raise BumpError("contact point and normal must be finite 3-vectors")
    if not all(math.isfinite(v) for v in (robot_x_m, robot_y_m, robot_yaw_rad)):
        raise BumpError("robot pose must be finite")
    c, s = math.cos(robot_yaw_rad), math.sin(robot_yaw_rad)
    point = (robot_x_m + c * p[0] - s * p[1], robot_y_m + s * p[0] + c * p[1])
    normal = (c * n[0] - s * n[1], s * n[0] + c * n[1])
    if math.hypot(*normal) < 0.2:
        raise BumpError("contact normal is nearly vertical: no wall direction")
    return point, normal
