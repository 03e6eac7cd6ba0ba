"""Ellipses from bumps: orientation, dilation, and no gaps along a straight wall."""

import math

import numpy as np
import pytest
from scipy import ndimage
from ubot5_planner.bump_obstacles import (
    BumpError,
    EllipseSizing,
    contact_in_grid_frame,
    ellipse_mask,
)
from ubot5_planner.occupancy_grid import GridGeometry, OccupancyGrid

FINE = GridGeometry(5.0, 5.0, 0.02, -2.5, -2.5)


def _extent(mask, geometry, direction):
    xs, ys = geometry.cell_centres()
    gx, gy = np.meshgrid(xs, ys)
    proj = gx[mask] * direction[0] + gy[mask] * direction[1]
    return proj.max() - proj.min()


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 90.0, 135.0])
def test_minor_axis_along_the_normal_major_axis_tangential(angle_deg):
    sizing = EllipseSizing(footprint_radius_m=0.25, patch_half_length_m=0.3)
    a = math.radians(angle_deg)
    normal = (math.cos(a), math.sin(a))
    tangent = (-normal[1], normal[0])
    mask = ellipse_mask(FINE, (0.0, 0.0), normal, sizing)
    assert _extent(mask, FINE, normal) == pytest.approx(2 * sizing.semi_minor_m, abs=0.05)
    assert _extent(mask, FINE, tangent) == pytest.approx(2 * sizing.semi_major_m, abs=0.05)


def test_dilation_keeps_the_footprint_off_the_contact_point():
    sizing = EllipseSizing(footprint_radius_m=0.27, patch_half_length_m=0.25)
    mask = ellipse_mask(FINE, (0.0, 0.0), (-1.0, 0.0), sizing)  # wall faces -x
    row, col = FINE.cell_of(-0.25, 0.0)
    assert mask[row, col]  # a robot centre 0.25 m from the contact is inside the obstacle
    row, col = FINE.cell_of(-0.30, 0.0)
    assert not mask[row, col]


def test_successive_bumps_at_the_stated_spacing_leave_no_gap():
    sizing = EllipseSizing()
    clearance = 0.20
    spacing = sizing.max_spacing_m(clearance)
    assert spacing > 0.5  # a bump per half metre of wall at least
    grid = OccupancyGrid(FINE)
    for k in range(5):
        grid.add_sensed_obstacle(ellipse_mask(FINE, (-1.0 + k * spacing, 0.0), (0.0, -1.0),
                                              sizing))
    band = grid.labels != 0
    xs, _ = FINE.cell_centres()
    inside = (xs > -1.0) & (xs < -1.0 + 4 * spacing)
    # the wall line y = 0 and a band `clearance` deep towards the robot (y < 0) are covered
    for y in np.arange(-clearance + 0.02, 0.001, 0.02):
        row, _ = FINE.cell_of(0.0, y)
        assert band[row, inside].all(), f"gap at y = {y:.2f} m"
    # and a wider spacing does open a gap
    grid = OccupancyGrid(FINE)
    for k in range(2):
        grid.add_sensed_obstacle(ellipse_mask(FINE, (k * 2.2 * sizing.semi_major_m, 0.0),
                                              (0.0, -1.0), sizing))
    _, count = ndimage.label(grid.labels == 2)
    assert count == 2


def test_contact_transformed_by_the_robot_pose():
    point, normal = contact_in_grid_frame([0.2, 0.1, 0.3], [-1.0, 0.0, 0.0], 1.0, 2.0,
                                          math.pi / 2)
    assert point == pytest.approx((0.9, 2.2))
    assert normal == pytest.approx((0.0, -1.0), abs=1e-12)


def test_bad_contacts_raise():
    with pytest.raises(BumpError):
        contact_in_grid_frame([0.2, 0.1, 0.3], [0.0, 0.0, 1.0], 0.0, 0.0, 0.0)
    with pytest.raises(BumpError):
        contact_in_grid_frame([math.nan, 0.1, 0.3], [1.0, 0.0, 0.0], 0.0, 0.0, 0.0)
    with pytest.raises(BumpError):
        ellipse_mask(FINE, (0.0, 0.0), (0.0, 0.0), EllipseSizing())
    with pytest.raises(BumpError):
        EllipseSizing(footprint_radius_m=-1.0)
