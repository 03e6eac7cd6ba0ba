"""ros2lite: a lightweight stand-in for ros2cli's ``ros2`` command (pure Python, rclpy only).

Implements the everyday verbs (run, topic, node, service, action, interface, pkg) with
ros2cli's syntax and output format; see tools/ros2lite/README.md.
"""

__version__ = '0.1.0'
