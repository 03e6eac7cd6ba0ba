"""The mobile-base modes: drive (free on wheels and casters) and balance (on two wheels)."""

import math

import numpy as np
import pytest
from ubot5_sim.pybullet_world import WallSegment, WorldError
from ubot5_sim.simulator import SimCommandError, SimConfig, Ubot5Simulator


@pytest.fixture(scope="module")
def drive():
    s = Ubot5Simulator(SimConfig(mode="drive", seed=4))
    yield s
    s.close()


def _drive_for(sim, linear_m_s, angular_rad_s, seconds):
    for _ in range(round(seconds / 0.05)):
        sim.command_base_velocity(linear_m_s, angular_rad_s)
        sim.step(round(0.05 / sim.dt_s))


def _yaw(orientation_xyzw):
    x, y, z, w = orientation_xyzw
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _pitch(orientation_xyzw):
    x, y, z, w = orientation_xyzw
    return math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))


def test_unknown_mode_is_rejected():
    with pytest.raises(WorldError, match="unknown simulator mode 'fly'"):
        Ubot5Simulator(SimConfig(mode="fly"))


def test_drive_mode_rests_on_the_floor_level(drive):
    drive.reset()
    drive.step(400)
    position, orientation = drive.world.base_pose()
    assert position[2] == pytest.approx(0.10, abs=0.003)  # base_link at the axle
    assert abs(_pitch(orientation)) < math.radians(1.0)
    touching = {c[0] for c in drive.world.contacts_with_robot(include_floor=True)}
    assert {"left_wheel_link", "right_wheel_link"} <= touching
    assert drive.world.contacts_with_robot() == []  # the floor only on request


def test_drive_mode_drives_straight_at_the_commanded_speed(drive):
    drive.reset()
    drive.step(400)
    start, _ = drive.world.base_pose()
    _drive_for(drive, 0.4, 0.0, 1.5)  # accelerate (the wheel motors need ~0.4 s)
    before, _ = drive.world.base_pose()
    pitch_max = 0.0
    for _ in range(20):
        _drive_for(drive, 0.4, 0.0, 0.05)
        pitch_max = max(pitch_max, abs(_pitch(drive.world.base_pose()[1])))
    after, orientation = drive.world.base_pose()
    speed = np.linalg.norm(after[:2] - before[:2]) / 1.0
    assert speed == pytest.approx(0.4, rel=0.05)
    assert abs(after[1] - start[1]) < 0.02 and abs(_yaw(orientation)) < math.radians(2.0)
    assert pitch_max < math.radians(3.0)  # the casters keep it from pitching over
    # The encoders see the truth while the wheels roll without slipping.
    assert drive.odometry.pose.x_m == pytest.approx(after[0] - start[0], abs=0.02)
    linear, _ = drive.world.base_velocity()
    assert linear[0] == pytest.approx(0.4, rel=0.05)


def test_drive_mode_turns_in_place(drive):
    drive.reset()
    drive.step(400)
    _drive_for(drive, 0.0, 0.8, 2.0)
    position, orientation = drive.world.base_pose()
    assert np.linalg.norm(position[:2]) < 0.03
    assert abs(_yaw(orientation)) > 1.0  # ~1.3 rad after the spin-up
    assert drive.odometry.pose.yaw_rad == pytest.approx(_yaw(orientation), abs=0.1)


def test_a_wall_stops_the_robot_and_the_wheels_slip_or_stall(drive):
    drive.reset()
    drive.spawn_walls([WallSegment(0.6, -1.0, 0.6, 1.0)], thickness_m=0.05, height_m=0.8)
    _drive_for(drive, 0.4, 0.0, 4.0)
    position, _ = drive.world.base_pose()
    contacts = drive.world.contacts_with_robot()
    drive.remove_objects()
    assert position[0] < 0.6 - 0.08  # the chassis' front is 0.08 m ahead of the axle
    assert position[0] > 0.2  # it got there
    assert contacts and all(force >= 0 for *_, force in contacts)
    assert {c[0] for c in contacts} <= {"left_end_effector", "right_end_effector", "base_link",
                                        "trunk_link", "left_forearm_link", "right_forearm_link"}


def test_balance_mode_takes_wheel_currents_not_cmd_vel():
    sim = Ubot5Simulator(SimConfig(mode="balance", seed=5))
    try:
        with pytest.raises(SimCommandError, match="balance mode"):
            sim.command_base_velocity(0.2, 0.0)
        with pytest.raises(SimCommandError, match="balance mode"):
            sim.command_positions(["left_wheel_joint"], [0.0])
        sim.step(200)
        assert sim.world.casters_down
        sim.command_currents(["left_wheel_joint", "right_wheel_joint"], [0.5, 0.5])
        assert not sim.world.casters_down
        sim.step(20)
        wheels = [sim.joint_names.index(n) for n in ("left_wheel_joint", "right_wheel_joint")]
        np.testing.assert_allclose(sim.true_current_a[wheels], 0.5)
        touching = {c[0] for c in sim.world.contacts_with_robot(include_floor=True)}
        assert not touching & {"front_caster_link", "rear_caster_link"}
    finally:
        sim.close()


def test_stand_mode_keeps_the_base_fixed():
    sim = Ubot5Simulator(SimConfig(seed=6))
    try:
        before, _ = sim.world.base_pose()
        _drive_for(sim, 0.4, 0.0, 0.5)
        after, _ = sim.world.base_pose()
        np.testing.assert_allclose(after, before)
        assert sim.odometry.pose.x_m > 0.05  # the wheels turn in the air
        with pytest.raises(WorldError, match="balance mode"):
            sim.world.retract_casters()
    finally:
        sim.close()


def test_imu_at_rest_reads_gravity_with_this_robots_bias_and_noise():
    sim = Ubot5Simulator(SimConfig(seed=7))
    try:
        readings = []
        for _ in range(300):
            sim.step(4)
            readings.append(sim.imu_reading())
        accel = np.array([r.linear_acceleration_m_s2 for r in readings])
        gyro = np.array([r.angular_velocity_rad_s for r in readings])
        truth = sim.imu.truth
        np.testing.assert_allclose(accel.mean(axis=0), [0, 0, 9.81] + truth.accel_bias_m_s2,
                                   atol=4 * truth.accel_noise_std_m_s2 / np.sqrt(300))
        np.testing.assert_allclose(gyro.mean(axis=0), truth.gyro_bias_rad_s,
                                   atol=4 * truth.gyro_noise_std_rad_s / np.sqrt(300))
        assert accel[:, 2].std() == pytest.approx(truth.accel_noise_std_m_s2, rel=0.25)
        other = Ubot5Simulator(SimConfig(seed=8))
        try:
            assert not np.allclose(other.imu.truth.gyro_bias_rad_s, truth.gyro_bias_rad_s)
        finally:
            other.close()
    finally:
        sim.close()


def test_imu_feels_the_base_accelerate_and_pitch(drive):
    drive.reset()
    drive.step(400)
    speeds, accels, pitch_rates = [], [], []
    for _ in range(40):  # 0.4 s of spin-up at the current limit
        drive.command_base_velocity(0.5, 0.0)
        drive.step(20)
        true = drive.imu.true_reading()
        speeds.append(drive.world.base_velocity()[0][0])
        accels.append(true.linear_acceleration_m_s2[0])
        pitch_rates.append(true.angular_velocity_rad_s[1])
    mean_accel = (speeds[-1] - speeds[0]) / (39 * 20 * drive.dt_s)
    assert mean_accel > 0.3
    # Specific force along x: the acceleration, plus gravity's share as the base pitches back.
    pitch = _pitch(drive.world.base_pose()[1])
    assert np.mean(accels[5:]) == pytest.approx(mean_accel - 9.81 * math.sin(pitch), abs=0.25)
    reading = drive.imu_reading()
    assert reading.linear_acceleration_m_s2.shape == (3,)


def test_link_velocity_of_an_end_effector_turning_in_place(drive):
    """Evaluation truth for the maze's contact log: an end-effector of a base turning in
    place moves at w x r (r its lever from the axle), not at the base's own ~0 speed."""
    drive.reset()
    drive.step(400)
    _drive_for(drive, 0.0, 0.8, 2.0)
    base, _ = drive.world.base_pose()
    _, angular = drive.world.base_velocity()
    link, _ = drive.world.link_pose("left_end_effector")
    expected = np.cross(angular, link - base)
    measured = drive.world.link_velocity("left_end_effector")
    assert np.linalg.norm(expected[:2]) > 0.05
    np.testing.assert_allclose(measured[:2], expected[:2], atol=0.02)
    with pytest.raises(WorldError):
        drive.world.link_velocity("no_such_link")
