"""sim_node's end-effector contact parameters: validated, and what they say reaches PyBullet.

The node is built in-process (its physics thread runs briefly; on the test session's
ROS_DOMAIN_ID, localhost only, as scripts/test.sh sets them)."""

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from ubot5_sim.sim_node import SimNode  # noqa: E402


def _node(*overrides: str) -> SimNode:
    args = ["--ros-args", "-p", "real_time_factor:=1.0", "-p", "rtf_report_period_s:=0.0"]
    for item in overrides:
        args += ["-p", item]
    rclpy.init(args=args)
    return SimNode()


def test_contact_parameters_reach_pybullet():
    node = None
    try:
        node = _node("end_effector_contact_stiffness_n_per_m:=20000.0",
                     "end_effector_contact_damping_n_s_per_m:=15.0")
        world = node.sim.world
        for link in ("left_end_effector", "right_end_effector"):
            assert world.link_contact(link) == pytest.approx((2e4, 15.0))
            assert world.link_friction(link) == pytest.approx(1.0)
    finally:
        if node is not None:
            node.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()


def test_default_is_the_seeds_rubber_model():
    node = None
    try:
        node = _node("seed:=2")
        contact = node.sim.end_effector_contact["right"]
        assert 2e4 < contact.stiffness_n_per_m < 8e4
        assert node.sim.world.link_contact("right_end_effector") == pytest.approx(
            (contact.stiffness_n_per_m, contact.damping_n_s_per_m))
    finally:
        if node is not None:
            node.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()


def test_negative_stiffness_rejected():
    try:
        with pytest.raises(InvalidParameterValueException,
                           match="end_effector_contact_stiffness"):
            _node("end_effector_contact_stiffness_n_per_m:=-1.0")
    finally:
        rclpy.try_shutdown()
