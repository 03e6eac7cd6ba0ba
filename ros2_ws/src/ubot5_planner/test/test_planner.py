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


def _obstacle_reach_m(planner: HarmonicPlanner, x_m: float) -> float:
    """How far below y = 0 the sensed obstacle reaches in the column at x [m]."""
    xs, ys = planner.geometry.cell_centres()
    col = int(np.argmin(np.abs(xs - x_m)))
    rows = np.flatnonzero(planner.grid.labels[:, col] == SENSED)
    return float(-ys[rows].min()) if rows.size else 0.0


def test_a_repeated_bump_goes_in_as_before_without_growth():
    planner = _planner()
    first = planner.insert_obstacle((0.0, 0.0), (0.0, -1.0))
    assert planner.insert_obstacle((0.02, 0.0), (0.0, -1.0)) < 0.1 * first
    assert _obstacle_reach_m(planner, 0.0) == pytest.approx(
        planner.sizing.footprint_radius_m, abs=planner.geometry.resolution_m)
    assert planner.bump_growths == 0


def test_repeated_bumps_grow_the_footprint_step_by_step_up_to_the_cap():
    planner = _planner(repeat_growth_m=0.08, repeat_growth_max_m=0.16)
    planner.insert_obstacle((0.0, 0.0), (0.0, -1.0))
    reach = [_obstacle_reach_m(planner, 0.0)]
    added = []
    for _ in range(3):
        added.append(planner.insert_obstacle((0.02, 0.0), (0.0, -1.0)))
        reach.append(_obstacle_reach_m(planner, 0.0))
    res = planner.geometry.resolution_m
    assert reach[0] == pytest.approx(planner.sizing.footprint_radius_m, abs=res)
    assert reach[1] == pytest.approx(reach[0] + 0.08, abs=res)
    assert reach[2] == pytest.approx(reach[0] + 0.16, abs=res)
    assert reach[3] == reach[2]  # at the cap: nothing more
    assert added[0] > 0 and added[1] > 0 and added[2] == 0
    assert planner.bump_growths == 3


def test_a_new_bump_is_not_grown():
    planner = _planner(repeat_growth_m=0.08)
    planner.insert_obstacle((0.0, 0.0), (0.0, -1.0))
    planner.insert_obstacle((0.02, 0.0), (0.0, -1.0))  # grown by 0.08
    planner.insert_obstacle((1.5, 0.0), (0.0, -1.0))  # a new wall: as sized
    assert planner.bump_growths == 1
    assert _obstacle_reach_m(planner, 1.5) == pytest.approx(
        planner.sizing.footprint_radius_m, abs=planner.geometry.resolution_m)


def test_the_no_path_second_try_puts_grown_bumps_in_again_ungrown():
    planner = _planner(repeat_growth_m=0.08)
    _wall_with_an_opening(planner)
    planner.insert_obstacle((GAP_HALF_M, 0.0), (0.0, -1.0))
    assert planner.bump_growths == 1
    plan = planner.plan(0.0, -2.0)
    assert not plan.no_path and planner.bump_shrinks == 1
    assert _obstacle_reach_m(planner, GAP_HALF_M) == pytest.approx(
        planner.sizing.footprint_radius_m, abs=planner.geometry.resolution_m)


def test_reset_and_configure_forget_the_growths():
    planner = _planner(repeat_growth_m=0.08)
    planner.insert_obstacle((0.0, 0.0), (0.0, -1.0))
    planner.insert_obstacle((0.0, 0.0), (0.0, -1.0))
    planner.reset()
    planner.insert_obstacle((0.0, 0.0), (0.0, -1.0))
    assert _obstacle_reach_m(planner, 0.0) == pytest.approx(
        planner.sizing.footprint_radius_m, abs=planner.geometry.resolution_m)
    planner.configure(planner.geometry)
    planner.insert_obstacle((0.0, 0.0), (0.0, -1.0))
    assert planner.bump_growths == 1


@pytest.mark.parametrize("growth, cap", [(-0.01, 0.16), (0.2, 0.16), (0.08, float("inf")),
                                         (float("nan"), 0.16)])
def test_bad_repeat_growth_is_refused(growth, cap):
    with pytest.raises(BumpError):
        HarmonicPlanner(repeat_growth_m=growth, repeat_growth_max_m=cap)
