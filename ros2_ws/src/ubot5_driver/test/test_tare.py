"""TareRecorder: settling of drifting current readings, max wait, motion, bad samples."""

import numpy as np
import pytest
from ubot5_description.actuators import load_actuator_table
from ubot5_driver.motor_model import MotorModel
from ubot5_driver.tare import TareError, TareRecorder

ARM = [f"right_arm_{j}_joint" for j in ("tilt", "pan", "twist", "elbow")]
RATE_HZ = 500.0
LSB = 0.0016


@pytest.fixture(scope="module")
def model():
    return MotorModel(load_actuator_table(), joint_names=ARM)


def drifting_currents(t, base, rise, tau_s, rng):
    """A reading after a current step: thermal rise with time constant tau, noise, ADC."""
    value = base + rise * (1.0 - np.exp(-t / tau_s)) + rng.normal(0.0, 0.004, base.size)
    return np.round(value / LSB) * LSB


def feed_until_tare(rec, base, rise, tau_s, positions=None, t_end=60.0, seed=0, start=0.0):
    rng = np.random.default_rng(seed)
    q = np.zeros(4) if positions is None else positions
    t = start
    rec.add(t, q(t) if callable(q) else q, drifting_currents(0.0, base, rise, tau_s, rng))
    rec.begin()
    while t < t_end:
        t += 1.0 / RATE_HZ
        rec.add(t, q(t) if callable(q) else q,
                drifting_currents(t - start, base, rise, tau_s, rng))
        tare = rec.poll()
        if tare is not None:
            return tare
    raise AssertionError("no tare")


def test_waits_for_the_thermal_drift_to_settle(model):
    base = np.array([1.5, 0.6, 0.3, 0.8])
    rise = np.array([0.2, 0.03, 0.008, 0.06])  # drift ~ I^2 (0.2 A after a 1.5 A step)
    rec = TareRecorder(ARM, model, window_s=2.0, slope_threshold_a_per_s=0.002, max_wait_s=30.0)
    tare = feed_until_tare(rec, base, rise, 5.0)
    assert tare.settled
    # slope 0.2/5 exp(-t/5) of the mean over a 2 s window falls below 2 mA/s at ~16 s
    assert 13.0 < tare.settle_wait_s < 20.0
    final = base + rise
    assert np.all(np.abs(tare.currents_a - final) < 0.012)  # remaining drift = thr * tau
    np.testing.assert_allclose(tare.torques_nm, model.joint_torques_nm(tare.currents_a))
    assert tare.joint_names == tuple(ARM)
    assert tare.samples == pytest.approx(2.0 * RATE_HZ, abs=2)
    # an immediate tare would have been off by almost the whole drift
    rec2 = TareRecorder(ARM, model)
    rng = np.random.default_rng(1)
    for k in range(100):
        rec2.add(k / RATE_HZ, np.zeros(4), drifting_currents(k / RATE_HZ, base, rise, 5.0, rng))
    quick = rec2.tare_now()
    assert not quick.settled
    assert abs(quick.currents_a[0] - final[0]) > 0.15


def test_max_wait_ends_an_unsettled_wait(model):
    rec = TareRecorder(ARM, model, window_s=1.0, max_wait_s=4.0)
    base, rise = np.full(4, 1.0), np.full(4, 5.0)  # tau 100 s: 50 mA/s, never settles in 4 s
    tare = feed_until_tare(rec, base, rise, 100.0)
    assert not tare.settled
    assert tare.settle_wait_s == pytest.approx(4.0, abs=0.01)


def test_moving_joints_are_not_settled(model):
    rec = TareRecorder(ARM, model, window_s=1.0, max_wait_s=3.0)
    moving = lambda t: np.array([0.01 * t, 0.0, 0.0, 0.0])  # noqa: E731  10 mrad/s creep
    tare = feed_until_tare(rec, np.full(4, 0.5), np.zeros(4), 1.0, positions=moving)
    assert not tare.settled
    steady = TareRecorder(ARM, model, window_s=1.0, max_wait_s=3.0)
    tare = feed_until_tare(steady, np.full(4, 0.5), np.zeros(4), 1.0)
    assert tare.settled and tare.settle_wait_s == pytest.approx(1.0, abs=0.01)


def test_history_before_the_request_counts(model):
    rec = TareRecorder(ARM, model, window_s=1.0)
    rng = np.random.default_rng(3)
    for k in range(1000):  # 2 s at rest
        rec.add(k / RATE_HZ, np.zeros(4), drifting_currents(0.0, np.full(4, 0.4), 0 * np.ones(4),
                                                            1.0, rng))
    rec.begin()
    tare = rec.poll()
    assert tare is not None and tare.settled and tare.settle_wait_s == 0.0


def test_bad_samples_and_reset(model):
    rec = TareRecorder(ARM, model)
    with pytest.raises(TareError):
        rec.tare_now()
    with pytest.raises(TareError):
        rec.add(0.0, np.zeros(3), np.zeros(4))
    with pytest.raises(TareError):
        rec.add(0.0, np.zeros(4), [0.0, np.nan, 0.0, 0.0])
    with pytest.raises(TareError):
        TareRecorder(ARM, model, window_s=0.0)
    rec.add(5.0, np.zeros(4), np.ones(4))
    rec.add(1.0, np.zeros(4), np.full(4, 2.0))  # time went back (simulator reset)
    np.testing.assert_allclose(rec.tare_now().currents_a, 2.0)


def test_a_wait_survives_a_time_reset(model):
    rec = TareRecorder(ARM, model, window_s=0.5, max_wait_s=5.0)
    rec.add(10.0, np.zeros(4), np.ones(4))
    rec.begin()
    rec.add(2.0, np.zeros(4), np.ones(4))  # time went back: history cleared, wait restarts
    assert rec.waiting and rec.poll() is None
    tare = None
    for k in range(1, 400):
        rec.add(2.0 + k / RATE_HZ, np.zeros(4), np.ones(4))
        tare = tare or rec.poll()
    assert tare is not None and tare.settled
    assert tare.settle_wait_s == pytest.approx(0.5, abs=0.01)
