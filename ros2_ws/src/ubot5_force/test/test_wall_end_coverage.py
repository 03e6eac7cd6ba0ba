"""The plan-view wall-end count: footprint from the URDF, distances, and the count's bounds."""

import numpy as np
import pytest
from ubot5_force.arm_kinematics import body_shapes, load_arm
from ubot5_force.wall_end_coverage import (
    CoverageError,
    PlanFootprint,
    _rectangle_distance,
    plan_footprint,
    rank_mirrored_placements,
    wall_end_coverage,
)


@pytest.fixture(scope="module")
def footprint():
    return plan_footprint(body_shapes(), load_arm("right").ground_z, 0.6)


def test_the_footprint_holds_the_chassis_front_wheels_and_casters(footprint):
    fronts = sorted(footprint.rectangles[:, 1])
    assert max(fronts) == pytest.approx(0.1)  # the wheels' fronts
    assert any(abs(r[1] - 0.08) < 1e-6 and abs(r[3] - 0.14) < 1e-6  # the chassis box
               for r in footprint.rectangles)
    wheels = [r for r in footprint.rectangles if r[2] > 0.18 or r[3] < -0.18]
    assert len(wheels) == 2
    assert sorted(d[0] for d in footprint.discs) == pytest.approx([-0.07, 0.07])


def test_a_low_wall_meets_only_the_wheels_and_casters():
    low = plan_footprint(body_shapes(), load_arm("right").ground_z, 0.05)
    assert all(r[2] > 0.18 or r[3] < -0.18 for r in low.rectangles)  # wheels only
    assert len(low.discs) == 2


def test_rectangle_distance_to_a_wall_crossing_it_and_one_ahead():
    rect = np.array([-0.1, 0.1, -0.1, 0.1])
    a = np.array([[0.0, -1.0], [0.5, -1.0]])
    b = np.array([[0.0, 1.0], [0.5, 1.0]])
    d = _rectangle_distance(a, b, rect, np.array([0.0, 0.3]))
    assert d[0, 0] == 0.0  # crosses the rectangle
    assert d[1, 0] == pytest.approx(0.4)
    assert d[1, 1] == pytest.approx(0.1)  # the wall moved 0.3 m closer


def test_without_spheres_the_body_is_always_first(footprint):
    result = wall_end_coverage(footprint, np.zeros((0, 2)), 0.04, trials=300)
    assert result.encounters > 200
    assert result.body_first == result.encounters
    assert sum(result.encounters_by_angle) == result.encounters


def test_a_row_of_spheres_across_and_ahead_of_the_body_feels_every_wall(footprint):
    row = [(0.3, y) for y in np.arange(-0.6, 0.61, 0.05)]
    result = wall_end_coverage(footprint, row, 0.04, trials=300)
    assert result.encounters > 200 and result.body_first == 0


def test_the_bumper_posture_leaves_wall_ends_to_the_body(footprint):
    result = wall_end_coverage(footprint, [(0.152, 0.188), (0.152, -0.188)], 0.04,
                               trials=500, seed=3)
    again = wall_end_coverage(footprint, [(0.152, 0.188), (0.152, -0.188)], 0.04,
                              trials=500, seed=3)
    assert result == again
    assert 0.05 < result.body_first_fraction < 0.3
    # the misses are walls running away from their end at less than 90 deg to the heading
    assert sum(result.body_first_by_angle[6:]) <= 0.1 * result.body_first


def test_bad_settings_raise(footprint):
    with pytest.raises(CoverageError):
        wall_end_coverage(footprint, [(0.2, 0.2)], 0.0)
    with pytest.raises(CoverageError):
        wall_end_coverage(footprint, [(np.nan, 0.2)], 0.04)
    with pytest.raises(CoverageError):
        wall_end_coverage(footprint, [(0.2, 0.2)], 0.04, start_ahead_m=0.1)
    with pytest.raises(CoverageError):
        plan_footprint(body_shapes(), 0.0, 0.0)
    empty = PlanFootprint(np.zeros((0, 4)), np.zeros((0, 3)))
    assert wall_end_coverage(empty, [(0.2, 0.2)], 0.04, trials=50).body_first == 0


def test_the_ranking_holds_every_pair_of_the_grid_fewest_first(footprint):
    xs, ys = (0.16, 0.26), (0.05, 0.15)
    settings = dict(trials=200, seed=2, step_m=0.004)
    ranked = rank_mirrored_placements(footprint, xs, ys, 0.04, **settings)
    fractions = {(x, y): wall_end_coverage(footprint, [(x, y), (x, -y)], 0.04,
                                           **settings).body_first_fraction
                 for x in xs for y in ys}
    assert {(p.x_m, p.abs_y_m): p.body_first_fraction for p in ranked} == fractions
    assert [p.body_first_fraction for p in ranked] == sorted(fractions.values())


def test_wide_spheres_across_the_front_leave_nothing_to_the_body(footprint):
    (only,) = rank_mirrored_placements(footprint, (0.18,), (0.12,), 0.12, trials=200, seed=2,
                                       step_m=0.004)
    assert only.body_first_fraction == 0.0


def test_an_empty_or_bad_grid_raises(footprint):
    with pytest.raises(CoverageError):
        rank_mirrored_placements(footprint, (), (0.1,), 0.04)
    with pytest.raises(CoverageError):
        rank_mirrored_placements(footprint, (0.2,), (-0.1,), 0.04)
    with pytest.raises(CoverageError):
        rank_mirrored_placements(footprint, (np.nan,), (0.1,), 0.04)
