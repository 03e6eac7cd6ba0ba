"""Node: plays a posture sequence on the arms through the joint position command topic."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from ament_index_python.packages import get_package_share_directory
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from ubot5_node_support.node_main import run_node

from ubot5_driver.posture_sequence import (
    PostureSequence,
    PostureSequenceError,
    postures_from_config,
)


class PosturePlayer(Node):
    def __init__(self):
        super().__init__("posture_player")

        def declare(name, default, description):
            return self.declare_parameter(
                name, default, ParameterDescriptor(description=description)).value

        rate_hz = declare("rate_hz", 100.0, "command rate [Hz]")
        self._loop = declare("loop", True, "repeat the sequence")
        self._joints = [j for j in declare(
            "joints", [""], "joints the sequence drives; empty = every *_arm_* joint") if j]
        sequence_file = declare("sequence_file", "", "YAML posture file; empty = the demo's")
        if rate_hz <= 0:
            raise ValueError("rate_hz must be positive")
        path = Path(sequence_file) if sequence_file else (
            Path(get_package_share_directory("ubot5_driver")) / "config" / "demo_postures.yaml")
        self._entries = yaml.safe_load(path.read_text())["postures"]
        self._sequence: PostureSequence | None = None
        self._start_time = None
        self._last_name = None
        command_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = self.create_publisher(JointState, "joint_position_commands", command_qos)
        self.create_subscription(JointState, "joint_states", self._on_joint_states,
                                 qos_profile_sensor_data)
        self.create_timer(1.0 / rate_hz, self._on_timer)
        self.get_logger().info(f"posture sequence from {path}; waiting for joint_states")

    def _on_joint_states(self, msg: JointState) -> None:
        if self._sequence is not None:
            return
        if not self._joints:
            self._joints = [name for name in msg.name if "_arm_" in name]
        try:
            index = [list(msg.name).index(j) for j in self._joints]
        except ValueError:
            self.get_logger().warning(f"joint_states lacks some of {self._joints}",
                                      throttle_duration_sec=5.0)
            return
        start = np.asarray(msg.position)[index]
        try:
            self._sequence = PostureSequence(self._joints, start,
                                             postures_from_config(self._joints, self._entries),
                                             loop=self._loop)
        except PostureSequenceError as exc:
            self.get_logger().error(f"cannot play the sequence: {exc}")
            raise SystemExit(1) from exc
        self._start_time = self.get_clock().now()
        looping = ", looping" if self._loop else ""
        self.get_logger().info(f"playing {len(self._entries)} postures "
                               f"({self._sequence.duration_s:.1f} s{looping})")

    def _on_timer(self) -> None:
        if self._sequence is None:
            return
        t = (self.get_clock().now() - self._start_time).nanoseconds * 1e-9
        positions, velocities, name = self._sequence.sample(t)
        if name != self._last_name:
            self.get_logger().info(f"-> {name}")
            self._last_name = name
        self._pub.publish(JointState(name=self._joints, position=positions.tolist(),
                                     velocity=velocities.tolist()))
        if self._sequence.finished(t):
            self.get_logger().info("sequence finished")
            raise SystemExit(0)


def main(args=None) -> None:
    """The player ends itself (SystemExit) when a non-looping sequence is done."""
    run_node("posture_player", PosturePlayer, args=args)


if __name__ == "__main__":
    main()
