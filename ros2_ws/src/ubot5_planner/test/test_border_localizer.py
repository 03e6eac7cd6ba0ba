import math

import numpy as np
import pytest
from ubot5_planner.border_localizer import (
    BorderLocalizer,
    BorderLocalizerConfig,
    LocalizerError,
)
from ubot5_planner.occupancy_grid import GridGeometry

GEOMETRY = GridGeometry(5.0, 5.0, 5.0 / 75, -0.5, -1.5)  # x in [-0.5, 4.5], y in [-1.5, 3.5]
INSET = 0.025


def localizer(**changes) -> BorderLocalizer:
    return BorderLocalizer(GEOMETRY, BorderLocalizerConfig(border_inset_m=INSET, **changes))


@pytest.mark.parametrize("point, normal, border, step", [
    ((-0.5 + INSET + 0.2, 1.0), (1.0, 0.0), "x_min", (-0.2, 0.0)),
    ((4.5 - INSET - 0.1, 1.0), (-1.0, 0.0), "x_max", (0.1, 0.0)),
    ((2.0, -1.5 + INSET - 0.05), (0.0, 1.0), "y_min", (0.0, 0.05)),  # beyond the face
    ((2.0, 3.5 - INSET - 0.25), (0.0, -1.0), "y_max", (0.0, 0.25)),
])
def test_a_bump_on_each_border_moves_the_offset_onto_its_face(point, normal, border, step):
    loc = localizer()
    correction = loc.observe(point, normal)
    assert correction.border == border
    np.testing.assert_allclose(loc.offset_m, step, atol=1e-12)
    corrected = np.asarray(point) + loc.offset_m
    axis = 0 if border.startswith("x") else 1
    face = {"x_min": -0.5 + INSET, "x_max": 4.5 - INSET,
            "y_min": -1.5 + INSET, "y_max": 3.5 - INSET}[border]
    assert corrected[axis] == pytest.approx(face)


def test_poses_and_paths_go_between_the_frames_by_the_offset():
    loc = localizer()
    loc.observe((-0.5 + INSET + 0.2, 0.0), (1.0, 0.0))
    loc.observe((1.0, -1.5 + INSET + 0.1), (0.0, 1.0))
    assert loc.pose_in_map((1.0, 2.0, 0.3)) == pytest.approx((0.8, 1.9, 0.3))
    np.testing.assert_allclose(loc.points_in_odom([[0.8, 1.9], [0.0, 0.0]]),
                               [[1.0, 2.0], [0.2, 0.1]])
    assert len(loc.corrections) == 2
    loc.reset()
    assert loc.pose_in_map((1.0, 2.0, 0.3)) == (1.0, 2.0, 0.3)


@pytest.mark.parametrize("point, normal, why", [
    ((-0.5 + INSET + 0.5, 1.0), (1.0, 0.0), "farther from the face than match_distance_m"),
    ((-0.5 + INSET + 0.1, 1.0), (-1.0, 0.0), "a wall facing the border (opposite normal)"),
    ((-0.5 + INSET + 0.1, 1.0), (0.0, 1.0), "a wall meeting the border (normal along it)"),
    ((2.0, 1.0), (1.0, 0.0), "the middle of the maze"),
    ((-0.5 + INSET + 0.02, 1.0), (1.0, 0.0), "on the border within min_miss_m of its face"),
])
def test_contacts_that_are_not_on_the_border_leave_the_offset(point, normal, why):
    loc = localizer()
    assert loc.observe(point, normal) is None, why
    np.testing.assert_array_equal(loc.offset_m, [0.0, 0.0])
    assert not loc.corrections


def test_a_normal_within_the_angle_counts_and_the_step_is_capped_and_scaled():
    loc = localizer(max_step_m=0.1, gain=0.5, max_normal_angle_rad=math.radians(30))
    tilted = (math.cos(math.radians(25)), math.sin(math.radians(25)))
    correction = loc.observe((-0.5 + INSET + 0.28, 0.0), tilted)
    assert correction.miss_m == pytest.approx(-0.28)
    np.testing.assert_allclose(loc.offset_m, [-0.1, 0.0])  # 0.5 x 0.28 = 0.14, capped at 0.1


def test_near_a_corner_the_nearer_face_takes_the_bump():
    loc = localizer(max_normal_angle_rad=math.radians(60))
    diagonal = (math.sqrt(0.5), math.sqrt(0.5))
    correction = loc.observe((-0.5 + INSET + 0.06, -1.5 + INSET + 0.2), diagonal)
    assert correction.border == "x_min"
    np.testing.assert_allclose(loc.offset_m, [-0.06, 0.0])


@pytest.mark.parametrize("changes", [
    {"border_inset_m": -0.1}, {"match_distance_m": 0.0}, {"max_step_m": math.nan},
    {"max_normal_angle_rad": math.pi / 2}, {"gain": 0.0}, {"gain": 1.5},
    {"min_miss_m": -0.01}, {"min_miss_m": 0.3},
])
def test_settings_out_of_their_domain_are_refused(changes):
    with pytest.raises(LocalizerError):
        BorderLocalizerConfig(**changes)


@pytest.mark.parametrize("point, normal", [
    ((math.nan, 0.0), (1.0, 0.0)), ((0.0, 0.0), (0.0, 0.0)), ((0.0, 0.0, 0.0), (1.0, 0.0)),
])
def test_bad_contacts_raise_a_domain_error(point, normal):
    with pytest.raises(LocalizerError):
        localizer().observe(point, normal)


def test_a_base_frame_contact_goes_into_the_map_with_the_offset_before_it_is_observed():
    """Facing -x at (0.0, 1.0) m by odometry, offset already -0.1 m in x: the sphere's contact
    0.19 m ahead lies at -0.29 m in the map, 0.185 m inside the x_min face (-0.475 m)."""
    loc = localizer()
    loc.offset_m = np.array([-0.1, 0.0])
    correction = loc.observe_contact([0.19, 0.0, 0.3], [-1.0, 0.0, 0.0], (0.0, 1.0, math.pi))
    assert correction.border == "x_min"
    assert correction.miss_m == pytest.approx(-0.185)
    np.testing.assert_allclose(loc.offset_m, [-0.285, 0.0], atol=1e-12)


def test_a_new_grid_moves_the_borders_and_keeps_the_offset():
    loc = localizer()
    loc.observe((-0.5 + INSET + 0.1, 0.0), (1.0, 0.0))
    loc.set_geometry(GridGeometry(4.0, 4.0, 0.05, -1.0, -2.0))  # x_min face now at -0.975 m
    np.testing.assert_allclose(loc.offset_m, [-0.1, 0.0])
    assert loc.observe((-0.5 + INSET + 0.1, 0.0), (1.0, 0.0)) is None  # 0.6 m from the face
    assert loc.observe((-1.0 + INSET + 0.05, 0.0), (1.0, 0.0)).border == "x_min"


def test_a_localizer_that_is_not_enabled_keeps_map_and_odom_the_same():
    loc = localizer(enabled=False)
    assert loc.observe((-0.5 + INSET + 0.2, 1.0), (1.0, 0.0)) is None  # a border bump
    assert loc.observe_contact([0.19, 0.0, 0.3], [-1.0, 0.0, 0.0], (0.0, 1.0, math.pi)) is None
    assert loc.observe_contact([0.19, 0.0, 0.3], [0.0, 0.0, 0.0], (0.0, 1.0, 0.0)) is None
    np.testing.assert_array_equal(loc.offset_m, [0.0, 0.0])
    assert loc.corrections == []
    assert loc.pose_in_map((1.0, 2.0, 0.3)) == (1.0, 2.0, 0.3)
    np.testing.assert_array_equal(loc.points_in_odom([[0.8, 1.9]]), [[0.8, 1.9]])
    with pytest.raises(LocalizerError):  # bad input is still refused
        loc.observe((math.nan, 1.0), (1.0, 0.0))
