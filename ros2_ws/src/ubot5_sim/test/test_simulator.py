"""The simulator core as a whole: stiction, the force fixture, commands, timeouts, objects."""

import numpy as np
import pytest
from ubot5_sim.pybullet_world import WallSegment, WorldError
from ubot5_sim.servo import ServoMode
from ubot5_sim.simulator import SimCommandError, SimConfig, Ubot5Simulator

RIGHT_ARM = [f"right_arm_{j}_joint" for j in ("tilt", "pan", "twist", "elbow")]


@pytest.fixture(scope="module")
def sim():
    s = Ubot5Simulator(SimConfig(seed=3))
    yield s
    s.close()


def _settle(sim, seconds=0.5):
    sim.step(int(seconds / sim.dt_s))


def _mean_current(sim, idx, seconds=0.2):
    samples = []
    for _ in range(int(seconds / (4 * sim.dt_s))):
        sim.step(4)
        samples.append(sim.measured_currents_a()[idx])
    return np.mean(samples, axis=0)


def test_rates_and_joint_order(sim):
    assert sim.dt_s == pytest.approx(0.0005)  # 2 kHz physics and servo
    assert len(sim.joint_names) == 11
    assert sim.table.joint_names == sim.joint_names


def test_small_load_held_by_stiction_without_current_change(sim):
    sim.reset()
    idx = [sim.joint_names.index(j) for j in RIGHT_ARM]
    _settle(sim)
    before = _mean_current(sim, idx)
    q_before = sim.joint_state()[0][idx]
    sim.apply_endpoint_force("right", [0.0, 0.0, -0.5])  # well inside the stiction band
    _settle(sim)
    during = _mean_current(sim, idx)
    q_during = sim.joint_state()[0][idx]
    sim.clear_endpoint_force("right")
    # Held: the encoders see a fraction of a milliradian (PyBullet's friction constraint is
    # slightly soft) and the currents change by far less than the load would need without
    # friction: the elbow carries 0.5 N x its horizontal lever, through Kt Rg Rp eta.
    elbow_x = sim.world.link_pose("right_forearm_link")[0][0]
    hand_x = sim.world.link_pose("right_end_effector")[0][0]
    k = RIGHT_ARM.index("right_arm_elbow_joint")
    frictionless_a = 0.5 * abs(hand_x - elbow_x) / (sim.table.torque_per_amp_nm[idx[k]] * 0.7)
    assert np.max(np.abs(q_during - q_before)) < 5e-4
    assert np.max(np.abs(during - before)) < 0.3 * frictionless_a


def test_larger_load_moves_the_arm_and_raises_currents(sim):
    sim.reset()
    idx = [sim.joint_names.index(j) for j in RIGHT_ARM]
    _settle(sim)
    before = _mean_current(sim, idx)
    sim.apply_endpoint_force("right", [0.0, 0.0, -8.0])
    _settle(sim, 1.0)
    during = _mean_current(sim, idx)
    truth = sim.applied_endpoint_forces_world_n()["right"]
    sim.clear_endpoint_force("right")
    np.testing.assert_allclose(truth, [0, 0, -8.0])
    assert np.max(np.abs(during - before)) > 0.2
    assert np.allclose(sim.applied_endpoint_forces_world_n()["right"], 0.0)


def test_force_for_a_duration_expires(sim):
    sim.reset()
    sim.apply_endpoint_force("left", [1.0, 0.0, 0.0], duration_s=0.01)
    sim.step(10)
    assert sim.applied_endpoint_forces_world_n()["left"][0] == 1.0
    sim.step(20)
    assert np.allclose(sim.applied_endpoint_forces_world_n()["left"], 0.0)


def test_position_command_tracks_and_clips(sim):
    sim.reset()
    warnings = sim.command_positions(["right_arm_tilt_joint", "right_arm_elbow_joint"],
                                     [0.6, 5.0])
    assert len(warnings) == 1 and "right_arm_elbow_joint" in warnings[0]
    _settle(sim, 1.5)
    q = sim.joint_state()[0]
    assert q[sim.joint_names.index("right_arm_tilt_joint")] == pytest.approx(0.6, abs=0.01)
    assert q[sim.joint_names.index("right_arm_elbow_joint")] == pytest.approx(np.pi / 2, abs=0.02)


@pytest.mark.parametrize("names, values, match", [
    (["right_arm_tilt_joint"], [float("nan")], "NaN or Inf"),
    (["nope"], [0.0], "unknown joint 'nope'"),
    (["right_arm_tilt_joint", "right_arm_pan_joint"], [0.1], "2 joint names but 1 values"),
    (["left_wheel_joint"], [0.1], "cmd_vel"),
    ([], [], "no joints"),
])
def test_bad_commands_rejected(sim, names, values, match):
    with pytest.raises(SimCommandError, match=match):
        sim.command_positions(names, values)
    with pytest.raises(SimCommandError, match=match):
        sim.command_currents(names, values)


def test_current_mode_falls_back_to_hold_when_commands_stop(sim):
    sim.reset()
    idx = sim.joint_names.index("right_arm_elbow_joint")
    warnings = sim.command_currents(["right_arm_elbow_joint"], [4.0])
    assert "clipped" in warnings[0]
    sim.step(20)
    assert sim.servo.mode[idx] == ServoMode.CURRENT
    assert sim.true_current_a[idx] == pytest.approx(sim.servo.current_limit_a[idx])
    sim.step(int(0.15 / sim.dt_s))
    sim.step(4)
    assert sim.servo.mode[idx] == ServoMode.POSITION
    assert any("right_arm_elbow_joint" in t for t in sim.timeouts)


def test_cmd_vel_turns_wheels_and_odometry_follows(sim):
    sim.reset()
    for _ in range(10):
        sim.command_base_velocity(0.2, 0.0)
        sim.step(200)
    assert sim.odometry.pose.x_m > 0.05
    assert abs(sim.odometry.pose.y_m) < 0.01
    with pytest.raises(SimCommandError):
        sim.command_base_velocity(float("inf"), 0.0)


def test_seed_draws_a_different_robot():
    a, b = Ubot5Simulator(SimConfig(seed=1)), Ubot5Simulator(SimConfig(seed=2))
    try:
        assert not np.allclose(a.truth.sense_gain_factor, b.truth.sense_gain_factor)
        assert not np.allclose(a.truth.stiction_nm, b.truth.stiction_nm)
    finally:
        a.close()
        b.close()


def test_objects_spawn_touch_and_remove(sim):
    sim.reset()
    walls = sim.spawn_walls([WallSegment(0.35, -0.5, 0.35, 0.5)], thickness_m=0.05,
                            height_m=0.8)
    bucket = sim.spawn_bucket(position_m=(0.6, 0.8, 0.0))
    assert sim.world.object_names() == sorted(walls + [bucket])
    sim.command_positions(["right_arm_tilt_joint", "right_arm_elbow_joint"], [0.9, -1.0])
    _settle(sim, 1.5)
    touching = {c[0] for c in sim.world.contacts_with_robot()}
    assert "right_end_effector" in touching
    assert sim.remove_objects() == 2
    with pytest.raises(WorldError, match="unknown objects"):
        sim.remove_objects(["wall_99"])
    with pytest.raises(WorldError):
        sim.spawn_walls([WallSegment(0, 0, 0, 0)], 0.05, 0.8)
