"""Interpolation, descent direction and streamlines over the solved potential."""

import math

import numpy as np
import pytest
from ubot5_planner.benchmark_grids import serpentine
from ubot5_planner.harmonic_solver import solve_log_potential
from ubot5_planner.occupancy_grid import FREE, GOAL, GridGeometry, OccupancyGrid
from ubot5_planner.planner import HarmonicPlanner
from ubot5_planner.potential_field import NoPathError, PotentialField


def _field(labels, resolution=0.1):
    ny, nx = labels.shape
    geometry = GridGeometry(nx * resolution, ny * resolution, resolution, 0.0, 0.0)
    return PotentialField(geometry, solve_log_potential(labels), labels)


def test_interpolation_matches_cell_values_at_centres_and_lies_between():
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 2.0)])
    field = planner.field()
    g = planner.geometry
    row, col = 30, 40
    x, y = g.centre_of(row, col)
    assert field.log_phi_at(x, y) == pytest.approx(field.log_phi[row, col], abs=1e-12)
    mid = field.log_phi_at(x + g.resolution_m / 2, y)
    lo, hi = sorted(field.log_phi[row, col:col + 2])
    assert lo <= mid <= hi


def test_direction_points_at_a_central_goal_along_the_symmetry_lines():
    planner = HarmonicPlanner()
    planner.set_goals([(0.0, 0.0)])
    field = planner.field()
    for x, y in [(-1.5, 0.0), (0.0, 1.2), (1.0, 1.0), (-1.7, -1.7), (0.7, 0.0)]:
        d = field.descent_direction(x, y)
        to_goal = math.atan2(-y, -x)
        error = math.remainder(d.heading_rad - to_goal, 2 * math.pi)
        # the goal cell's centre is the grid centre, positions sit inside cells: a few degrees
        assert abs(error) < math.radians(4), (x, y, math.degrees(error))
        assert d.method == "gradient"


def test_streamline_reaches_the_goal_through_a_long_serpentine():
    labels = serpentine(75, 3)
    field = _field(labels)
    rows, cols = np.nonzero(labels == FREE)
    far = np.argmax(rows * 1000 - cols * (rows == rows.max()))  # last corridor
    x, y = field.geometry.centre_of(rows[far], cols[far])
    path = field.streamline(x, y)
    end = field.geometry.cell_of(*path[-1])
    assert labels[end] == GOAL
    assert len(path) > 500  # it had to wind through every corridor
    values = [field.log_phi_at(px, py) for px, py in path]
    assert all(b > a for a, b in zip(values, values[1:]))  # u strictly decreasing


def test_streamline_never_enters_obstacles():
    labels = serpentine(60, 4)
    field = _field(labels)
    assert labels[52, 30] == FREE
    path = field.streamline(*field.geometry.centre_of(52, 30))
    for px, py in path:
        row, col = field.geometry.cell_of(px, py)
        assert labels[row, col] in (FREE, GOAL)


def test_no_path_is_reported_from_a_closed_room():
    grid = OccupancyGrid(GridGeometry())
    grid.set_goals([(2.0, 2.0)])
    mask = np.zeros(grid.labels.shape, dtype=bool)
    mask[35, :] = True
    grid.add_sensed_obstacle(mask)
    field = PotentialField(grid.geometry, solve_log_potential(grid.labels), grid.labels)
    assert not field.reachable_from(0.0, -2.0)
    with pytest.raises(NoPathError):
        field.descent_direction(0.0, -2.0)
    with pytest.raises(NoPathError):
        field.streamline(0.0, -2.0)
    assert field.reachable_from(0.0, 1.5)


def test_position_inside_an_obstacle_still_gets_a_way_out():
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 0.0)])
    planner.insert_obstacle((0.0, 0.0), (1.0, 0.0))
    field = planner.field()
    d = field.descent_direction(0.0, 0.0)  # centre of the inserted ellipse
    assert d.method == "search"
    plan = planner.plan(0.0, 0.0)
    assert not plan.no_path
    assert planner.grid.labels[planner.geometry.cell_of(*plan.path_m[-1])] == GOAL
