"""HarmonicPlanner: the second try with shorter bump patches when the bumps leave no path."""

import numpy as np
import pytest
from ubot5_planner.bump_obstacles import BumpError, EllipseSizing
from ubot5_planner.occupancy_grid import SENSED
from ubot5_planner.planner import HarmonicPlanner

GAP_HALF_M = 0.45  # a 0.9 m opening in a wall across the grid at y = 0


def _wall_with_an_opening(planner: HarmonicPlanner, closed: bool = False) -> None:
    """Known wall along y = 0 (one cell row band) but for |x| < GAP_HALF_M, felt at both
    ends of the opening (tangent along the wall)."""
    xs, ys = planner.geometry.cell_centres()
    band = np.abs(ys)[:, None] < planner.geometry.resolution_m
    wall = band & ((np.abs(xs)[None, :] >= GAP_HALF_M) | closed)
    planner.grid.add_known_obstacle(wall)
    for x in (-GAP_HALF_M, GAP_HALF_M):
        planner.insert_obstacle((x, 0.0), (0.0, -1.0))


def _planner(**kwargs) -> HarmonicPlanner:
    planner = HarmonicPlanner(**kwargs)
    planner.set_goals([(0.0, 2.0)])
    return planner


def test_full_ellipses_close_the_opening_without_the_second_try():
    planner = _planner(no_path_patch_half_length_m=None)
    _wall_with_an_opening(planner)
    plan = planner.plan(0.0, -2.0)
    assert plan.no_path and planner.bump_shrinks == 0


def test_shorter_patches_open_it_and_the_path_goes_through_it():
    planner = _planner()
    _wall_with_an_opening(planner)
    sensed_before = np.count_nonzero(planner.grid.labels == SENSED)
    plan = planner.plan(0.0, -2.0)
    assert not plan.no_path and planner.bump_shrinks == 1
    assert "put in again" in plan.message
    crossing = plan.path_m[np.argmin(np.abs(plan.path_m[:, 1]))]
    assert abs(crossing[0]) < GAP_HALF_M - planner.sizing.footprint_radius_m + 0.07
    assert np.linalg.norm(plan.path_m[-1] - (0.0, 2.0)) < 0.2
    assert 0 < np.count_nonzero(planner.grid.labels == SENSED) < sensed_before
    # the footprint stays: every contact point's cell still an obstacle
    for x in (-GAP_HALF_M, GAP_HALF_M):
        row, col = planner.geometry.cell_of(x, 0.0)
        assert planner.grid.labels[row, col] != 0


def test_a_closed_wall_stays_no_path_and_later_bumps_go_in_at_full_size():
    planner = _planner()
    _wall_with_an_opening(planner, closed=True)
    plan = planner.plan(0.0, -2.0)
    assert plan.no_path and "still no path" in plan.message
    assert planner.bump_shrinks == 1
    again = planner.plan(0.0, -2.0)  # nothing left to shorten: a plain no path
    assert again.no_path and planner.bump_shrinks == 1 and "put in again" not in again.message
    added = planner.insert_obstacle((1.5, -1.0), (1.0, 0.0))
    full = HarmonicPlanner().insert_obstacle((1.5, -1.0), (1.0, 0.0))
    assert added == full


def test_a_path_needs_no_second_try():
    planner = _planner()
    planner.insert_obstacle((1.0, 0.0), (0.0, -1.0))
    sensed = planner.grid.labels.copy()
    assert not planner.plan(0.0, -2.0).no_path
    assert planner.bump_shrinks == 0 and np.array_equal(planner.grid.labels, sensed)


def test_a_no_path_patch_longer_than_the_bumps_is_refused():
    with pytest.raises(BumpError):
        HarmonicPlanner(sizing=EllipseSizing(0.27, 0.1), no_path_patch_half_length_m=0.2)
