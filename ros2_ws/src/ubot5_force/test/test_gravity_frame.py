"""Gravity-aligned frame: rotation of known forces, gravity in base axes, the stale-tilt gate,
the IMU tilt filter, and the force estimator with gravity from the tilt."""

import math

import numpy as np
import pytest
from ubot5_force.arm_model import ArmModel, arm_joint_names
from ubot5_force.force_estimator import EstimatorConfig, ForceEstimator
from ubot5_force.gravity_frame import (
    StaleTiltError,
    TiltGate,
    gravity_in_base_m_s2,
    rotation_stabilized_from_base,
)
from ubot5_force.tilt_estimator import TiltEstimator, TiltEstimatorError

NAMES = ["left_wheel_joint", "right_wheel_joint", "trunk_joint"] + list(
    arm_joint_names("left") + arm_joint_names("right"))


def test_known_pitch_rotates_a_known_force():
    # Leaning forward 30 deg (positive pitch, REP 103): a push along the base's x axis points
    # forward and 30 deg down; a force along the base's -z is partly backward in the level frame.
    r = rotation_stabilized_from_base(0.0, math.radians(30.0))
    np.testing.assert_allclose(r @ [10.0, 0.0, 0.0], [10 * math.cos(math.pi / 6), 0.0, -5.0],
                               atol=1e-12)
    np.testing.assert_allclose(r @ [0.0, 0.0, -10.0], [-5.0, 0.0, -10 * math.cos(math.pi / 6)],
                               atol=1e-12)
    np.testing.assert_allclose(r @ [0.0, 3.0, 0.0], [0.0, 3.0, 0.0], atol=1e-12)
    # Roll 90 deg about x (left side up): the base's +y is world up.
    np.testing.assert_allclose(rotation_stabilized_from_base(math.pi / 2, 0.0) @ [0, 1, 0],
                               [0, 0, 1], atol=1e-12)


def test_gravity_in_base_is_the_world_vertical_seen_from_the_base():
    roll, pitch = 0.1, -0.3
    g = gravity_in_base_m_s2(roll, pitch)
    np.testing.assert_allclose(rotation_stabilized_from_base(roll, pitch) @ g, [0, 0, -9.81],
                               atol=1e-12)
    # leaning forward, gravity has a forward component in base axes
    assert gravity_in_base_m_s2(0.0, 0.2)[0] == pytest.approx(9.81 * math.sin(0.2))


def test_gate_gives_no_rotation_for_stale_or_nan_tilt():
    gate = TiltGate(max_age_s=0.05)
    with pytest.raises(StaleTiltError, match="no tilt"):
        gate.rotation_for(1.0)
    gate.set_tilt(1.00, 0.0, math.radians(30.0))
    np.testing.assert_allclose(gate.to_stabilized(1.02, [[10.0, 0.0, 0.0]]),
                               [[10 * math.cos(math.pi / 6), 0.0, -5.0]], atol=1e-12)
    gate.rotation_for(0.97)  # the IMU sample may be the newer one
    with pytest.raises(StaleTiltError, match="ms from the sample"):
        gate.rotation_for(1.06)
    gate.set_tilt(1.07, math.nan, 0.1)
    with pytest.raises(StaleTiltError, match="NaN"):
        gate.rotation_for(1.07)
    with pytest.raises(ValueError):
        TiltGate(0.0)


def _specific_force(roll, pitch, forward_accel=0.0):
    """What a perfect accelerometer reads: R^T (a - g), a forward horizontal acceleration."""
    r = rotation_stabilized_from_base(roll, pitch)
    return r.T @ (np.array([forward_accel, 0.0, 0.0]) + [0.0, 0.0, 9.81])


def test_tilt_filter_converges_learns_bias_and_removes_known_acceleration():
    roll, pitch, dt = 0.05, -0.12, 0.002
    est = TiltEstimator(correction_gain_1_s=2.0, bias_gain_1_s2=0.5)
    bias = np.array([0.01, -0.02, 0.0])
    est.update(bias, _specific_force(0.0, 0.0), None)  # starts level, truth is tilted
    for _ in range(int(30.0 / dt)):
        e = est.update(bias, _specific_force(roll, pitch), dt)
    assert e.roll_rad == pytest.approx(roll, abs=1e-4)
    assert e.pitch_rad == pytest.approx(pitch, abs=1e-4)
    assert (e.gyro_bias_x_rad_s, e.gyro_bias_y_rad_s) == pytest.approx((0.01, -0.02), abs=1e-4)
    # a steady 1 m/s^2 forward acceleration fools the accelerometer unless it is passed in
    fooled, told = TiltEstimator(), TiltEstimator()
    reading = _specific_force(0.0, pitch, forward_accel=1.0)
    for k in range(int(5.0 / dt)):
        a = fooled.update(np.zeros(3), reading, None if k == 0 else dt)
        b = told.update(np.zeros(3), reading, None if k == 0 else dt, 1.0)
    assert abs(a.pitch_rad - pitch) > math.radians(5.0)
    assert b.pitch_rad == pytest.approx(pitch, abs=1e-3)
    with pytest.raises(TiltEstimatorError):
        told.update([math.nan, 0, 0], reading, dt)
    with pytest.raises(TiltEstimatorError):
        told.update(np.zeros(3), reading, -dt)
    assert told.estimate.pitch_rad == b.pitch_rad  # bad input leaves the state alone


def test_estimator_with_tilted_gravity_reads_zero_on_a_moved_unloaded_arm():
    """Arm moved after its tare on a base pitched 8 deg: the true joint torques are those of
    the tilted gravity; with the tilt's gravity the estimate stays ~0, without it does not."""
    truth = ArmModel()
    truth.set_gravity(gravity_in_base_m_s2(0.0, math.radians(8.0)))
    q0 = np.array([0, 0, 0, 0.3, 0.1, 0.0, 0.2, 0.3, 0.1, 0.0, 0.2])
    q1 = np.array([0, 0, 0, 0.9, 0.4, -0.2, -0.5, 0.9, 0.4, -0.2, -0.5])

    def torques(q):
        truth.update(NAMES, q)
        tau = np.zeros(len(NAMES))
        tau[3:] = truth.gravity_torques_stack().ravel()
        return tau

    results = {}
    for tilt_aware in (False, True):
        est = ForceEstimator(EstimatorConfig(auto_tare=False))
        if tilt_aware:
            est.set_gravity_base(gravity_in_base_m_s2(0.0, math.radians(8.0)))
        for arm in ("left", "right"):
            est.tare(arm, NAMES, q0, torques_nm=torques(q0))
        results[tilt_aware] = est.update(0.0, NAMES, q1, torques_nm=torques(q1)).force_n
    np.testing.assert_allclose(results[True], 0.0, atol=1e-6)
    assert np.linalg.norm(results[False], axis=1).min() > 0.1
    # the base tilts with the arm still (posture unchanged): the cached g(q) follows gravity
    tilted_q1 = torques(q1)
    truth.set_gravity([0.0, 0.0, -9.81])
    est = ForceEstimator(EstimatorConfig(auto_tare=False))
    for arm in ("left", "right"):
        est.tare(arm, NAMES, q0, torques_nm=torques(q0))
    np.testing.assert_allclose(est.update(0.0, NAMES, q1, torques_nm=torques(q1)).force_n,
                               0.0, atol=1e-6)
    est.set_gravity_base(gravity_in_base_m_s2(0.0, math.radians(8.0)))
    np.testing.assert_allclose(est.update(0.002, NAMES, q1, torques_nm=tilted_q1).force_n,
                               0.0, atol=1e-6)


def test_tilt_filter_takes_the_acceleration_from_wheel_rates():
    """Rolling forward with a steady 1 m/s^2 at a constant pitch: the wheel rate grows by
    a / r per second; the filter differentiates it and is not fooled."""
    pitch, dt, r = -0.05, 0.002, 0.1
    est = TiltEstimator(wheel_radius_m=r)
    reading = _specific_force(0.0, pitch, forward_accel=1.0)
    for k in range(int(20.0 / dt)):  # the bias integral's slow mode: ~3.4 s
        e = est.update(np.zeros(3), reading, None if k == 0 else dt,
                       mean_wheel_rate_rad_s=k * dt * 1.0 / r)
    assert est.forward_acceleration_m_s2 == pytest.approx(1.0, abs=1e-3)
    assert e.pitch_rad == pytest.approx(pitch, abs=1e-3)
    with pytest.raises(TiltEstimatorError):
        TiltEstimator().update(np.zeros(3), reading, dt, mean_wheel_rate_rad_s=1.0)
