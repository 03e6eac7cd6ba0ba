"""Path points read from CDR bytes agree with rclpy's deserialization."""

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.serialization import serialize_message
from ubot5_console.path_cdr import PathCdrError, path_points


@pytest.mark.parametrize("count", [0, 1, 7, 400])
def test_points_match_the_message(count):
    rng = np.random.default_rng(count)
    path = Path()
    path.header.frame_id = "odom"
    expected = rng.normal(size=(count, 2))
    for k, (x, y) in enumerate(expected):
        pose = PoseStamped()
        pose.header.frame_id = "x" * (k % 5)  # every string length, so every padding
        pose.header.stamp.sec = k
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.position.z = 1.5
        pose.pose.orientation.w = 1.0
        path.poses.append(pose)
    frame, points = path_points(serialize_message(path))
    assert frame == "odom"
    np.testing.assert_array_equal(points, expected.reshape(-1, 2))


def test_truncated_and_foreign_bytes():
    path = Path()
    path.poses = [PoseStamped(), PoseStamped()]
    data = serialize_message(path)
    with pytest.raises(PathCdrError, match="truncated|implausible"):
        path_points(data[:-20])
    with pytest.raises(PathCdrError, match="little-endian"):
        path_points(b"\x00\x00\x00\x00" + data[4:])
