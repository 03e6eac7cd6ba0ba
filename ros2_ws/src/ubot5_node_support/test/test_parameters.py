import pytest
from ubot5_node_support.parameters import ParameterRangeError, declare_described


class FakeParameter:
    def __init__(self, value):
        self.value = value


class FakeNode:
    """Stands in for rclpy's Node: records the descriptors, returns an override if given."""

    def __init__(self, overrides=None):
        self.overrides = overrides or {}
        self.descriptors = {}

    def declare_parameter(self, name, default, descriptor):
        self.descriptors[name] = descriptor
        return FakeParameter(self.overrides.get(name, default))


def test_description_range_and_read_only():
    node = FakeNode()
    assert declare_described(node, "rate_hz", 500.0, "rate [Hz]", 1.0, 1000.0,
                             read_only=True) == 500.0
    descriptor = node.descriptors["rate_hz"]
    assert descriptor.description == "rate [Hz]" and descriptor.read_only
    assert descriptor.floating_point_range[0].to_value == 1000.0
    assert declare_described(node, "mode", "stand", "mode") == "stand"
    assert not node.descriptors["mode"].floating_point_range


def test_out_of_range_value_rejected():
    with pytest.raises(ParameterRangeError, match="rate_hz = 5000.0 outside"):
        declare_described(FakeNode({"rate_hz": 5000.0}), "rate_hz", 500.0, "rate", 1.0, 1000.0)
