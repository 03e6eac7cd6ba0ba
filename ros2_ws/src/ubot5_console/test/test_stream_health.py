"""Stream health: missing, ok, stale by age, bad samples, latched streams whose source left."""

import math

import pytest
from ubot5_console.stream_health import BAD, MISSING, OK, STALE, StreamHealth


def test_missing_ok_stale_sequence():
    h = StreamHealth("odom", 0.5)
    assert h.status(10.0).state == MISSING and h.status(10.0).age_s is None
    h.received(10.0)
    assert h.status(10.2).state == OK
    assert h.status(10.2).age_s == pytest.approx(0.2)
    stale = h.status(10.6)
    assert stale.state == STALE and "0.6 s" in stale.reason


def test_bad_sample_until_a_good_one():
    h = StreamHealth("left_arm/wrench", 0.5)
    h.received(1.0)
    h.rejected(1.1, "NaN or Inf in force")
    assert h.status(1.2).state == BAD and "NaN" in h.status(1.2).reason
    h.received(1.3)
    assert h.status(1.35).state == OK


def test_latched_stream_goes_stale_only_without_publisher():
    h = StreamHealth("planner/grid", math.inf)
    h.received(0.0)
    assert h.status(1e6).state == OK
    h.source_present(False)
    assert h.status(1e6).state == STALE and "publisher is gone" in h.status(1e6).reason
    h.source_present(True)
    assert h.status(1e6).state == OK


def test_invalid_threshold():
    with pytest.raises(ValueError):
        StreamHealth("x", 0.0)
