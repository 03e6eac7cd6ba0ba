"""Payload estimator: the weight the hands took up since start(), low-passed, at the hands."""

import math

import numpy as np
import pytest
from ubot5_driver.payload_estimator import PayloadEstimator, PayloadEstimatorError

HANDS = np.array([[0.3, 0.1, 0.35], [0.3, -0.1, 0.35]])


def test_weight_taken_up_since_start_low_passed():
    est = PayloadEstimator(time_constant_s=0.3)
    squeeze = np.array([[0.0, -15.0, -1.0], [0.0, 15.0, -1.0]])  # before: no load
    assert est.update(0.01, squeeze, HANDS).mass_kg == 0.0  # stopped
    est.start()
    assert est.update(0.01, squeeze, HANDS).mass_kg == 0.0  # the reference
    carried = squeeze + np.array([0.0, 0.0, -9.22])  # 1.88 kg shared by the two hands
    masses = [est.update(0.01, carried, HANDS).mass_kg for _ in range(300)]
    assert masses[29] == pytest.approx(1.88 * (1 - math.exp(-1.0)), rel=0.02)  # at 0.3 s
    assert masses[-1] == pytest.approx(1.88, rel=1e-3)
    payload = est.update(0.01, carried, HANDS)
    np.testing.assert_allclose(payload.position_base_m, [0.3, 0.0, 0.35], atol=1e-9)
    lifted = squeeze + np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 5.0]])  # pushed up: no payload
    for _ in range(300):
        payload = est.update(0.01, lifted, HANDS)
    assert payload.mass_kg == pytest.approx(0.0, abs=1e-3)
    est.stop()
    assert est.update(0.01, carried, HANDS).mass_kg == 0.0


def test_payload_sits_at_the_force_weighted_hands():
    est = PayloadEstimator(time_constant_s=0.01)
    est.start()
    est.update(0.01, np.zeros((2, 3)), HANDS)
    for _ in range(100):
        payload = est.update(0.01, np.array([[0.0, 0.0, -3.0], [0.0, 0.0, -1.0]]), HANDS)
    np.testing.assert_allclose(payload.position_base_m, [0.3, 0.05, 0.35], atol=1e-6)
    assert payload.mass_kg == pytest.approx(4.0 / 9.81, rel=1e-6)


def test_bad_input_rejected():
    with pytest.raises(PayloadEstimatorError):
        PayloadEstimator(time_constant_s=0.0)
    est = PayloadEstimator()
    est.start()
    with pytest.raises(PayloadEstimatorError):
        est.update(0.01, np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(PayloadEstimatorError):
        est.update(0.01, np.full((2, 3), math.nan), HANDS)
    with pytest.raises(PayloadEstimatorError):
        est.update(0.0, np.zeros((2, 3)), HANDS)
