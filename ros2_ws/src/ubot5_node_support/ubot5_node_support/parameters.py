"""Declaring node parameters with descriptions and checked ranges."""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor


class ParameterRangeError(ValueError):
    """A parameter value outside its declared range."""


def declare_described(node, name: str, default, description: str, low: float | None = None,
                      high: float | None = None, read_only: bool = False):
    """Declare `name` on `node` with a description (and a [low, high] range for numbers);
    returns its value, raising ParameterRangeError when it lies outside the range."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high)]
    value = node.declare_parameter(name, default, descriptor).value
    if low is not None and not low <= value <= high:
        raise ParameterRangeError(f"{name} = {value} outside [{low}, {high}]")
    return value
