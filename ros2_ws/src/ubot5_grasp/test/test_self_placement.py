"""Self-placement core: the centre from a lateral probe, the drive distance, wheel odometry,
the odometry drive, and targets pulled inside the reach."""

import math

import numpy as np
import pytest
from ubot5_grasp.reach_limit import ReachLimitError, clamp_to_reach
from ubot5_grasp.self_placement import (
    OdometryDrive,
    PlacementError,
    PlacementSettings,
    WheelOdometry,
    center_from_lateral_probe,
    drive_distance_m,
)

R, S = 0.10, 0.38


def test_settings_are_validated():
    with pytest.raises(PlacementError):
        PlacementSettings(target_ahead_m=-0.1)
    with pytest.raises(PlacementError):
        PlacementSettings(max_speed_m_s=math.nan)
    with pytest.raises(PlacementError):
        PlacementSettings(min_contact_gap_m=0.5, max_contact_gap_m=0.4)


def test_center_is_the_mean_of_the_two_contacts():
    s = PlacementSettings()
    left, right = np.array([0.26, 0.15, 0.5]), np.array([0.28, -0.13, 0.49])
    assert center_from_lateral_probe(left, right, s) == pytest.approx([0.27, 0.01])


@pytest.mark.parametrize("left, right", [
    ((0.27, -0.14, 0.5), (0.27, 0.14, 0.5)),  # swapped: the arms crossed
    ((0.27, 0.02, 0.5), (0.27, -0.02, 0.5)),  # nothing between the hands
    ((0.27, math.nan, 0.5), (0.27, -0.14, 0.5)),
])
def test_implausible_contacts_are_rejected(left, right):
    with pytest.raises(PlacementError):
        center_from_lateral_probe(left, right, PlacementSettings())


def test_drive_distance_tolerance_sign_and_clip():
    s = PlacementSettings(target_ahead_m=0.25, tolerance_m=0.01, max_drive_m=0.1)
    assert drive_distance_m([0.255, 0.0, 0.5], s) == 0.0
    assert drive_distance_m([0.30, 0.0, 0.5], s) == pytest.approx(0.05)
    assert drive_distance_m([0.20, 0.0, 0.5], s) == pytest.approx(-0.05)
    assert drive_distance_m([0.60, 0.0, 0.5], s) == pytest.approx(0.1)
    with pytest.raises(PlacementError):
        drive_distance_m([math.inf, 0.0, 0.5], s)


def test_odometry_rolls_turns_and_ignores_pitch_without_rolling():
    odo = WheelOdometry(R, S)
    odo.update([0.0, 0.0], 0.0)
    odo.update([0.5, 0.5], 0.0)  # rolled 5 cm straight
    assert odo.pose() == pytest.approx((0.05, 0.0, 0.0))
    # The body pitches back 0.1 rad on the spot: the encoders (relative to the body) turn
    # by +0.1 rad, the axle does not move.
    odo.update([0.6, 0.6], -0.1)
    assert odo.pose()[0] == pytest.approx(0.05)
    odo.mark()
    odo.update([0.6 - 0.2, 0.6 + 0.2], -0.1)  # turn in place
    x, y, yaw = odo.pose()
    assert (x, y) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert yaw == pytest.approx(R * 0.4 / S)
    with pytest.raises(PlacementError):
        odo.update([math.nan, 0.0], 0.0)


def test_drive_reaches_the_distance_and_settles():
    s = PlacementSettings(settle_s=0.5)
    drive = OdometryDrive(0.05, 0.0, s)
    x, t, dt, lag = 0.0, 0.0, 0.01, 0.0  # a plant that follows the speed with a lag
    while not drive.done:
        v = drive.speed(t, x)
        assert abs(v) <= s.max_speed_m_s + 1e-12
        lag += (v - lag) * dt / 0.3
        x += lag * dt
        t += dt
    assert not drive.timed_out
    assert abs(x - 0.05) < 0.006
    assert drive.speed(t, x) == 0.0


def test_drive_times_out():
    s = PlacementSettings(timeout_s=1.0)
    drive = OdometryDrive(0.05, 0.0, s)
    assert drive.speed(0.5, 0.0) > 0.0
    assert drive.speed(1.5, 0.0) == 0.0  # the robot did not move at all
    assert drive.done and drive.timed_out


def test_clamp_to_reach():
    shoulder = np.array([0.0, 0.17, 0.54])
    inside = shoulder + np.array([0.2, 0.0, -0.05])
    point, moved = clamp_to_reach(inside, shoulder, 0.38, 0.005)
    assert not moved and point == pytest.approx(inside)
    outside = shoulder + np.array([0.4, 0.1, -0.05])
    point, moved = clamp_to_reach(outside, shoulder, 0.38, 0.005)
    assert moved
    assert np.linalg.norm(point - shoulder) == pytest.approx(0.375)
    direction = (outside - shoulder) / np.linalg.norm(outside - shoulder)
    assert (point - shoulder) / 0.375 == pytest.approx(direction)
    with pytest.raises(ReachLimitError):
        clamp_to_reach([math.nan, 0.0, 0.0], shoulder, 0.38)
    with pytest.raises(ReachLimitError):
        clamp_to_reach(outside, shoulder, 0.004, 0.005)
