import numpy as np
import pytest
from ubot5_driver.posture_sequence import (
    Posture,
    PostureSequence,
    PostureSequenceError,
    postures_from_config,
)


def test_minimum_jerk_segments_reach_and_hold_targets():
    seq = PostureSequence(["a", "b"], [0.0, 0.0],
                          [Posture("p1", np.array([1.0, -1.0]), move_s=2.0, hold_s=1.0),
                           Posture("p2", np.array([0.0, 0.0]), move_s=1.0)])
    q, qd, name = seq.sample(0.0)
    assert np.allclose(q, 0) and np.allclose(qd, 0) and name == "p1"
    q, qd, _ = seq.sample(1.0)
    assert np.allclose(q, [0.5, -0.5])
    assert np.allclose(qd, [15 / 16, -15 / 16])  # peak minimum-jerk rate 1.875/T
    q, qd, name = seq.sample(2.5)
    assert np.allclose(q, [1.0, -1.0]) and np.allclose(qd, 0) and name == "p1"
    q, _, name = seq.sample(10.0)
    assert np.allclose(q, 0) and name == "p2" and seq.finished(10.0)


def test_loop_wraps_and_velocity_matches_finite_difference():
    seq = PostureSequence(["a"], [0.0], [Posture("p", np.array([1.0]), 1.0, 0.5)], loop=True)
    assert seq.sample(1.5 + 0.3)[0] == pytest.approx(seq.sample(0.3)[0])
    h = 1e-6
    numeric = (seq.sample(0.4 + h)[0] - seq.sample(0.4 - h)[0]) / (2 * h)
    assert numeric == pytest.approx(seq.sample(0.4)[1], rel=1e-5)


def test_config_keeps_unnamed_joints_and_rejects_unknown():
    postures = postures_from_config(["a", "b"], [
        {"name": "one", "positions_rad": {"a": 0.5}},
        {"name": "two", "positions_rad": {"b": 0.2}, "move_s": 1.0}])
    assert np.allclose(postures[1].positions_rad, [0.5, 0.2])
    with pytest.raises(PostureSequenceError, match="unknown joints"):
        postures_from_config(["a"], [{"name": "x", "positions_rad": {"zz": 1.0}}])
    with pytest.raises(PostureSequenceError, match="finite"):
        PostureSequence(["a"], [float("nan")], postures_from_config(["a"], [{"name": "x"}]))
