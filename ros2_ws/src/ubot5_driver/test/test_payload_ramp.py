"""A held object's mass ramped into the balance model."""

import math

import pytest
from ubot5_driver.payload_ramp import PayloadLimits, PayloadRamp, PayloadRampError

POINT = (0.3, 0.0, 0.45)


def test_the_mass_moves_linearly_over_the_ramp_then_stays():
    ramp = PayloadRamp()
    assert ramp.mass_at(0.0) == 0.0
    ramp.request(10.0, 1.88, POINT, 1.0)
    assert ramp.mass_at(10.0) == pytest.approx(0.0)
    assert ramp.mass_at(10.25) == pytest.approx(0.47)
    assert ramp.mass_at(10.5) == pytest.approx(0.94)
    assert ramp.mass_at(11.0) == pytest.approx(1.88)
    assert ramp.mass_at(30.0) == pytest.approx(1.88)
    assert ramp.position_base_m.tolist() == list(POINT)


def test_a_new_request_starts_from_the_mass_in_effect():
    ramp = PayloadRamp()
    ramp.request(0.0, 2.0, POINT, 2.0)
    assert ramp.mass_at(1.0) == pytest.approx(1.0)
    ramp.request(1.0, 0.0, POINT, 1.0)  # dropped half-way in: down from 1 kg
    assert ramp.mass_at(1.5) == pytest.approx(0.5)
    assert ramp.mass_at(2.0) == 0.0


def test_no_ramp_is_at_once_and_a_clock_restart_ends_the_ramp():
    ramp = PayloadRamp()
    ramp.request(5.0, 1.0, POINT, 0.0)
    assert ramp.mass_at(5.0) == 1.0
    ramp.request(5.0, 3.0, POINT, 4.0)
    assert ramp.mass_at(0.1) == 3.0  # the sensors' clock went back (simulator reset)


def test_bad_requests_are_refused_and_change_nothing():
    ramp = PayloadRamp(PayloadLimits(max_mass_kg=3.0, max_distance_m=0.8, max_ramp_s=5.0))
    ramp.request(0.0, 1.0, POINT, 0.0)
    bad = [(math.nan, 1.0, POINT, 0.0), (1.0, -0.1, POINT, 0.0), (1.0, 3.5, POINT, 0.0),
           (1.0, math.nan, POINT, 0.0), (1.0, 1.0, (0.3, math.inf, 0.4), 0.0),
           (1.0, 1.0, (0.3, 0.4), 0.0), (1.0, 1.0, (0.9, 0.0, 0.0), 0.0),
           (1.0, 1.0, POINT, -1.0), (1.0, 1.0, POINT, 6.0), (1.0, 1.0, POINT, math.nan)]
    for args in bad:
        with pytest.raises(PayloadRampError):
            ramp.request(*args)
    assert ramp.mass_at(2.0) == 1.0 and ramp.target_kg == 1.0
