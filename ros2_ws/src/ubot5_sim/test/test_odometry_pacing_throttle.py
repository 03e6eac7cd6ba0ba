import math

import pytest
from ubot5_sim.maze_file import load_maze_segments
from ubot5_sim.odometry import DiffDriveOdometry
from ubot5_sim.pacing import RealTimePacer
from ubot5_sim.pybullet_world import WorldError


def test_straight_and_turning_odometry():
    odom = DiffDriveOdometry(wheel_radius_m=0.1, wheel_separation_m=0.4)
    odom.update(0.0, 0.0, 0.0)
    odom.update(10.0, 10.0, 1.0)  # both wheels 1 m forward
    assert odom.pose.x_m == pytest.approx(1.0)
    assert odom.pose.y_m == pytest.approx(0.0)
    assert odom.linear_velocity_m_s == pytest.approx(1.0)
    # Right wheel 0.2*pi/2 m further than the left: a quarter turn left on the spot.
    quarter = 0.4 * math.pi / 2 / 0.1
    odom.update(10.0 - quarter / 2, 10.0 + quarter / 2, 1.0)
    assert odom.pose.yaw_rad == pytest.approx(math.pi / 2)
    assert odom.pose.x_m == pytest.approx(1.0)


def test_wheel_velocities_invert_the_kinematics():
    odom = DiffDriveOdometry(0.1, 0.4)
    left, right = odom.wheel_velocities_for(0.5, 1.0)
    assert (left + right) / 2 * 0.1 == pytest.approx(0.5)
    assert (right - left) * 0.1 / 0.4 == pytest.approx(1.0)


class FakeClock:
    def __init__(self):
        self.now = 0.0
        self.slept = []

    def __call__(self):
        return self.now

    def sleep(self, s):
        self.slept.append(s)
        self.now += s


def test_pacer_sleeps_to_the_real_time_factor_and_does_not_burst():
    clock = FakeClock()
    pacer = RealTimePacer(2.0, max_lag_s=0.1, clock=clock, sleep=clock.sleep)
    pacer.wait(1.0)
    assert clock.now == pytest.approx(0.5)
    clock.now += 5.0  # a stall far beyond max_lag_s
    pacer.wait(1.1)
    assert len(clock.slept) == 1  # no sleep, and the schedule restarts from here
    pacer.wait(1.3)
    assert clock.slept[-1] == pytest.approx(0.1)
    fast = RealTimePacer(0.0, clock=clock, sleep=clock.sleep)
    fast.wait(100.0)
    assert len(clock.slept) == 2


def test_maze_file(tmp_path):
    good = tmp_path / "maze.yaml"
    good.write_text("walls:\n  - [0, 0, 1, 0]\n  - [1, 0, 1, 1]\n")
    segments = load_maze_segments(good)
    assert len(segments) == 2 and segments[1].y1 == 1.0
    bad = tmp_path / "bad.yaml"
    bad.write_text("walls:\n  - [0, 0, 1]\n")
    with pytest.raises(WorldError, match="wall 0"):
        load_maze_segments(bad)
    with pytest.raises(WorldError, match="cannot read"):
        load_maze_segments(tmp_path / "missing.yaml")


def test_real_time_factor_report():
    from ubot5_sim.pacing import RealTimeFactorReport

    clock = FakeClock()
    report = RealTimeFactorReport(1.0, clock=clock)
    assert report.update(0.0) is None
    clock.now = 0.5
    assert report.update(2.0) is None
    clock.now = 1.0
    assert report.update(4.0).startswith("real-time factor 4.00")


def test_stamps_carry_into_the_seconds():
    from ubot5_sim.sim_node import stamp_from_seconds

    for t in (0.0, 0.9999999999, 1.0, 2.4995, 12345.0000000004):
        stamp = stamp_from_seconds(t)
        assert 0 <= stamp.nanosec < 1_000_000_000
        assert abs(stamp.sec + stamp.nanosec * 1e-9 - t) < 1e-9
