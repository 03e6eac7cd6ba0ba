"""Message views: what the page gets from each message, and what is refused."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped, WrenchStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from sensor_msgs.msg import Image, JointState
from ubot5_console import message_views as views
from ubot5_console.map_layers import MapLayerError


def _odom(x=1.0, y=2.0, yaw=0.5, frame="odom"):
    msg = Odometry()
    msg.header.frame_id = frame
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return msg


def test_pose_view_and_frame_check():
    pose = views.pose_view(_odom(), "odom")
    assert pose["x"] == 1.0 and pose["y"] == 2.0 and pose["yaw"] == pytest.approx(0.5, abs=1e-4)
    with pytest.raises(views.MessageError, match="grid is in 'map'"):
        views.pose_view(_odom(), "map")
    with pytest.raises(views.MessageError, match="NaN"):
        views.pose_view(_odom(x=math.nan), None)
    degenerate = _odom()
    degenerate.pose.pose.orientation.w = degenerate.pose.pose.orientation.z = 0.0
    with pytest.raises(views.MessageError, match="quaternion"):
        views.pose_view(degenerate, None)


def test_wrench_and_joint_values():
    w = WrenchStamped()
    w.header.frame_id = "base_link"
    w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = 3.0, 0.0, -4.0
    assert views.wrench_view(w) == {"force_n": [3.0, 0.0, -4.0], "magnitude_n": 5.0,
                                    "frame_id": "base_link"}
    w.wrench.force.y = math.inf
    with pytest.raises(views.MessageError, match="NaN or Inf"):
        views.wrench_view(w)
    js = JointState(name=["a", "b"], effort=[0.1, -0.2])
    assert views.joint_values_view(js, "currents") == {"a": 0.1, "b": -0.2}
    with pytest.raises(views.MessageError, match="2 names but 1"):
        views.joint_values_view(JointState(name=["a", "b"], effort=[0.1]), "currents")
    with pytest.raises(views.MessageError, match="NaN"):
        views.joint_values_view(JointState(name=["a"], effort=[math.nan]), "currents")


def test_grid_potential_path_goals():
    grid = OccupancyGrid()
    grid.header.frame_id = "odom"
    grid.info.width, grid.info.height, grid.info.resolution = 3, 2, 0.5
    grid.info.origin.orientation.w = 1.0
    grid.data = [0, 100, 70, 0, 0, -1]
    geometry, payload = views.grid_view(grid, 100)
    assert (geometry.width, geometry.height, payload["counts"]["sensed_obstacle"]) == (3, 2, 1)
    image = Image(width=3, height=2, step=12, encoding="32FC1", is_bigendian=0)
    image.data = np.array([[0, -1, -2], [-3, -4, np.nan]], dtype="<f4").tobytes()
    assert views.potential_view(image, geometry)["min"] == -4.0
    image.width, image.step = 2, 8
    with pytest.raises(MapLayerError, match="2 x 2|2 x 3"):
        views.potential_view(image, geometry)
    path = Path()
    path.header.frame_id = "odom"
    path.poses = [PoseStamped(pose=Pose(position=Point(x=float(k), y=0.0))) for k in range(3)]
    assert views.path_view(path, "odom", 10)["points"] == [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]
    path.header.frame_id = "map"
    with pytest.raises(views.MessageError, match="path in frame 'map'"):
        views.path_view(path, "odom", 10)
    goals = PoseArray()
    goals.header.frame_id = "odom"
    goals.poses = [Pose(position=Point(x=1.0, y=2.0))]
    assert views.goals_view(goals, "odom") == [[1.0, 2.0]]
