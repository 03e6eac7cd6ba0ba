"""maze/scoring.py's contact check against the true walls."""

import math
from types import SimpleNamespace

import pytest
from ubot5_experiments.maze.scoring import contact_wall_distance_m, horizontal_normal_error_deg

# one wall along y = 1 m from x = 0 to 2 m, 0.05 m thick: its surface at y = 0.975 m
MAZE = SimpleNamespace(segments=(SimpleNamespace(x0=0.0, y0=1.0, x1=2.0, y1=1.0),),
                       thickness_m=0.05)
LEVEL = (0.0, 0.0, 0.0, 1.0)


def yaw(angle_rad):
    return (0.0, 0.0, math.sin(angle_rad / 2), math.cos(angle_rad / 2))


def test_a_point_on_the_wall_surface_is_at_zero():
    assert contact_wall_distance_m(MAZE, (0.0, 0.275, 0.4), (1.0, 0.7, 0.0), LEVEL) == (
        pytest.approx(0.0, abs=1e-9))


def test_the_base_yaw_places_the_point():
    # facing +y (yaw 90 deg), 0.2 m ahead of a base at y 0.5: the point is at y 0.7
    assert contact_wall_distance_m(MAZE, (0.2, 0.0, 0.4), (1.0, 0.5, 0.0), yaw(math.pi / 2)) == (
        pytest.approx(0.275))
    # facing -y, the same point is 0.2 m behind the base: y 0.3
    assert contact_wall_distance_m(MAZE, (0.2, 0.0, 0.4), (1.0, 0.5, 0.0), yaw(-math.pi / 2)) == (
        pytest.approx(0.675))
    # left of a base facing +x is +y
    assert contact_wall_distance_m(MAZE, (0.0, 0.2, 0.4), (1.0, 0.5, 0.0), LEVEL) == (
        pytest.approx(0.275))


def test_past_the_wall_end_the_distance_is_to_the_end():
    assert contact_wall_distance_m(MAZE, (0.0, 0.0, 0.0), (2.3, 1.4, 0.0), LEVEL) == (
        pytest.approx(0.5 - 0.025))


def test_inside_the_wall_is_zero_and_an_unnormalised_quaternion_is_normalised():
    assert contact_wall_distance_m(MAZE, (0.0, 0.0, 0.0), (1.0, 1.01, 0.0), LEVEL) == 0.0
    assert contact_wall_distance_m(MAZE, (0.2, 0.0, 0.4), (1.0, 0.5, 0.0),
                                   tuple(3 * v for v in yaw(math.pi / 2))) == (
        pytest.approx(0.275))


@pytest.mark.parametrize("point, orientation", [((math.nan, 0, 0), LEVEL),
                                                 ((0, 0, 0), (0, 0, 0, 0)),
                                                 ((0, 0, 0), (0, 0, math.inf, 1))])
def test_bad_input_raises(point, orientation):
    with pytest.raises(ValueError):
        contact_wall_distance_m(MAZE, point, (1.0, 0.5, 0.0), orientation)


def test_false_contacts_and_the_demo_summary():
    from ubot5_experiments.maze.dds_crossing import CrossingResult
    from ubot5_experiments.maze.demo import contact_summary

    def contact(source, distance_m):
        return {"time_s": 1.0, "arm": "left", "source": source, "force_n": 6.0,
                "deflection_m": 0.02, "wall_distance_m": distance_m}

    result = CrossingResult(success=True, state="arrived", message="", time_s=1.0, bumps=1,
                            distance_m=1.0, truth_path=None, odom_path=None, labels=None,
                            final_path=None, log10_phi=None, final_truth_xy=(0.0, 0.0),
                            goal_error_m=0.0, wall_time_s=1.0)
    assert contact_summary(result) == "contact events: none"
    result.contacts = [contact("deflection", 0.01), contact("force", 0.36),
                       contact("stall", 0.5), contact("deflection", 0.08)]
    assert [c["wall_distance_m"] for c in result.false_contacts()] == [0.36, 0.08]
    assert result.false_contacts(sources=("deflection",), beyond_m=0.1) == []
    assert contact_summary(result) == (
        "contact events: 2 deflection, 1 force, 1 stall; sensed points from the true walls: "
        "at most 0.360 m, 2 more than 0.05 m off (no wall there)")


def _rz(angle_rad):
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]


def test_normal_error_in_the_floor_plane():
    # a base facing +y: its -x normal (a wall ahead) is the world's -y
    assert horizontal_normal_error_deg((-1.0, 0.0, 0.0), _rz(math.pi / 2), (0.0, -1.0, 0.0)) == (
        pytest.approx(0.0, abs=1e-9))
    tilted = (-math.cos(0.5), math.sin(0.5), 0.3)  # 0.5 rad off, a vertical part ignored
    assert horizontal_normal_error_deg(tilted, _rz(0.0), (-2.0, 0.0, -1.0)) == (
        pytest.approx(math.degrees(0.5)))
    assert horizontal_normal_error_deg((1.0, 0.0, 0.0), _rz(0.0), (-1.0, 0.0, 0.0)) == (
        pytest.approx(180.0))
    assert math.isnan(horizontal_normal_error_deg((0.0, 0.0, 1.0), _rz(0.0), (1.0, 0.0, 0.0)))
