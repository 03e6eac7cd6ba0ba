"""The held object's mass to the balance model: sent at the lift, points re-sent as the hands
move (the ramp left, not a new one), taken back when the grasp stops holding."""

import math

import numpy as np
import pytest
from ubot5_grasp.payload_handoff import PayloadHandoff, PayloadHandoffError

HANDS = np.array([[0.27, 0.10, 0.49], [0.27, -0.10, 0.49]])


def test_the_mass_comes_in_at_the_lift_and_goes_at_the_set_down():
    handoff = PayloadHandoff(ramp_s=1.0)
    handoff.begin(1.88)
    for phase in ("approach", "push", "squeeze"):
        assert handoff.update(10.0, phase, HANDS) is None
    sent = handoff.update(10.0, "lift", HANDS)
    assert sent.mass_kg == 1.88 and sent.ramp_s == 1.0
    np.testing.assert_allclose(sent.position_base_m, [0.27, 0.0, 0.49])
    assert handoff.in_model
    assert handoff.update(10.02, "lift", HANDS + [0.0, 0.0, 0.005]) is None  # under 2 cm
    assert handoff.update(12.0, "hold", HANDS) is None
    assert handoff.update(30.0, "holding", HANDS) is None
    dropped = handoff.update(31.0, "set_down", HANDS)
    assert dropped.mass_kg == 0.0 and dropped.ramp_s == 0.0
    assert not handoff.in_model
    assert handoff.update(31.02, "release", HANDS) is None


def test_a_point_update_keeps_the_ramp_that_is_left():
    handoff = PayloadHandoff(ramp_s=1.0, move_threshold_m=0.02)
    handoff.begin(2.0)
    handoff.update(5.0, "lift", HANDS)
    moved = handoff.update(5.4, "lift", HANDS + [0.0, 0.0, 0.03])
    assert moved.mass_kg == 2.0 and moved.ramp_s == pytest.approx(0.6)
    np.testing.assert_allclose(moved.position_base_m, [0.27, 0.0, 0.52])
    later = handoff.update(7.0, "hold", HANDS + [-0.03, 0.0, 0.03])
    assert later.ramp_s == 0.0  # the ramp is over: the point only


def test_no_mass_given_sends_nothing_and_a_failure_takes_the_mass_back():
    handoff = PayloadHandoff()
    handoff.begin(0.0)
    assert handoff.update(1.0, "lift", HANDS) is None
    assert handoff.update(2.0, "done", HANDS) is None
    handoff.begin(1.0)
    assert handoff.update(3.0, "lift", HANDS).mass_kg == 1.0
    assert handoff.update(3.5, "release", HANDS).mass_kg == 0.0  # lost in the lift


def test_bad_input_is_refused():
    with pytest.raises(PayloadHandoffError, match="ramp"):
        PayloadHandoff(ramp_s=-1.0)
    with pytest.raises(PayloadHandoffError, match="threshold"):
        PayloadHandoff(move_threshold_m=0.0)
    handoff = PayloadHandoff()
    for mass in (math.nan, -0.5, math.inf):
        with pytest.raises(PayloadHandoffError, match="mass"):
            handoff.begin(mass)
    handoff.begin(1.0)
    with pytest.raises(PayloadHandoffError, match="hand positions"):
        handoff.update(0.0, "lift", [[0.2, 0.1, math.nan], [0.2, -0.1, 0.5]])
    with pytest.raises(PayloadHandoffError, match="hand positions"):
        handoff.update(0.0, "lift", HANDS[:1])
    assert not handoff.in_model
