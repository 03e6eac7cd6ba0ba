"""ImuGravity: the tilt of an IMU stream and gravity in base axes when it moved enough."""

import math

import numpy as np
import pytest
from ubot5_force.imu_gravity import ImuGravity
from ubot5_force.tilt_estimator import TiltEstimator, TiltEstimatorError

G = 9.81


def _accel(pitch_rad):
    """The specific force of a resting IMU pitched forward (nose down) by `pitch_rad`: gravity
    then pulls along +x of the base."""
    return (-G * math.sin(pitch_rad), 0.0, G * math.cos(pitch_rad))


def test_level_stream_reports_no_gravity_change():
    tracker = ImuGravity(TiltEstimator(), update_rad=0.002)
    updates = [tracker.update(0.002 * k, (0, 0, 0), _accel(0.0)) for k in range(50)]
    assert all(u.gravity_base_m_s2 is None for u in updates)
    assert abs(updates[-1].pitch_rad) < 1e-9


def test_pitched_base_gives_gravity_in_base_axes():
    pitch = math.radians(10.0)
    tracker = ImuGravity(TiltEstimator(), update_rad=0.002)
    first = tracker.update(0.0, (0, 0, 0), _accel(pitch))
    assert first.pitch_rad == pytest.approx(pitch, abs=1e-9)
    np.testing.assert_allclose(first.gravity_base_m_s2,
                               [G * math.sin(pitch), 0.0, -G * math.cos(pitch)], atol=1e-9)
    # the same tilt again: no new gravity until it moves by more than the threshold
    assert tracker.update(0.002, (0, 0, 0), _accel(pitch)).gravity_base_m_s2 is None


def test_small_moves_accumulate_to_an_update():
    tracker = ImuGravity(TiltEstimator(correction_gain_1_s=1e3), update_rad=0.01)
    reported = []
    for k in range(40):  # a 0.5 mrad step per sample, accelerometer-driven
        u = tracker.update(0.002 * k, (0, 0, 0), _accel(0.0005 * k))
        if u.gravity_base_m_s2 is not None:
            reported.append(u.pitch_rad)
    assert reported, "no gravity update over a 20 mrad ramp"
    assert all(b - a > 0.01 for a, b in zip([0.0] + reported, reported))


def test_repeated_stamp_is_skipped_and_time_going_back_restarts():
    tracker = ImuGravity(TiltEstimator(), update_rad=0.002)
    tracker.update(1.0, (0, 0, 0), _accel(0.0))
    assert tracker.update(1.0, (0, 0, 0), _accel(0.0)) is None
    restarted = tracker.update(0.5, (0, 0, 0), _accel(math.radians(5.0)))
    # a restart takes the accelerometer's tilt as it is, and gravity from level again
    assert restarted.pitch_rad == pytest.approx(math.radians(5.0), abs=1e-9)
    assert restarted.gravity_base_m_s2 is not None


def test_bad_sample_raises_and_keeps_the_state():
    tracker = ImuGravity(TiltEstimator(), update_rad=0.002)
    tracker.update(0.0, (0, 0, 0), _accel(0.1))
    with pytest.raises(TiltEstimatorError):
        tracker.update(0.002, (0, float("nan"), 0), _accel(0.1))
    after = tracker.update(0.004, (0, 0, 0), _accel(0.1))
    assert after.pitch_rad == pytest.approx(0.1, abs=1e-3)


def test_threshold_is_validated():
    with pytest.raises(ValueError):
        ImuGravity(TiltEstimator(), update_rad=float("nan"))
