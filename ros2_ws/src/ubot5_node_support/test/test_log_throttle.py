from ubot5_node_support.log_throttle import KeyedThrottle


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_keyed_throttle_per_message():
    clock = FakeClock()
    throttle = KeyedThrottle(interval_s=2.0, clock=clock)
    assert throttle.admit("a") == "a"
    assert throttle.admit("a") is None
    assert throttle.admit("b") == "b"
    clock.now = 2.5
    assert throttle.admit("a") == "a (repeated 1 more times)"


def test_keys_separate_from_the_text_logged():
    clock = FakeClock()
    throttle = KeyedThrottle(interval_s=1.0, clock=clock)
    assert throttle.admit("stale", "stale input (60 ms old)") == "stale input (60 ms old)"
    assert throttle.admit("stale", "stale input (70 ms old)") is None
    clock.now = 1.5
    assert throttle.admit("stale", "stale input (80 ms old)") == (
        "stale input (80 ms old) (repeated 1 more times)")
