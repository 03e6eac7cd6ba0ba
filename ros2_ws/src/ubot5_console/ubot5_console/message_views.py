"""ROS messages as the page shows them: plain dicts in SI units, checked (finite values,
matching lengths, frames). Each function raises MessageError (or MapLayerError) for a message
that must not be shown."""

from __future__ import annotations

import math

import numpy as np

from ubot5_console.json_values import finite, finite_list
from ubot5_console.map_layers import (
    GridGeometry,
    MapLayerError,
    grid_payload,
    image_32fc1,
    path_payload,
    potential_payload,
    yaw_from_quaternion,
)


class MessageError(ValueError):
    """A message that cannot be shown as it is (the page shows the stream as bad)."""


def _all_finite(values, what: str) -> None:
    if not all(math.isfinite(v) for v in values):
        raise MessageError(f"NaN or Inf in {what}")


def _check_frame(frame_id: str, grid_frame: str | None, what: str) -> None:
    if grid_frame is not None and frame_id != grid_frame:
        raise MessageError(f"{what} in frame '{frame_id}' but the grid is in '{grid_frame}' "
                           "(the console does not transform)")


def pose_view(odom, grid_frame: str | None) -> dict:
    """nav_msgs/Odometry -> {"x", "y" [m], "yaw" [rad], "v" [m/s], "w" [rad/s], "frame_id"}."""
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    v, w = odom.twist.twist.linear.x, odom.twist.twist.angular.z
    _all_finite((p.x, p.y, v, w), "odometry")
    try:
        yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
    except MapLayerError as exc:
        raise MessageError(f"odometry: {exc}") from None
    _check_frame(odom.header.frame_id, grid_frame, "odometry")
    return {"x": finite(p.x), "y": finite(p.y), "yaw": finite(yaw), "v": finite(v),
            "w": finite(w), "frame_id": odom.header.frame_id}


def wrench_view(wrench) -> dict:
    """geometry_msgs/WrenchStamped -> {"force_n": [x, y, z] [N], "magnitude_n", "frame_id"}."""
    f = wrench.wrench.force
    _all_finite((f.x, f.y, f.z), "force")
    return {"force_n": finite_list((f.x, f.y, f.z), 3),
            "magnitude_n": finite(math.sqrt(f.x * f.x + f.y * f.y + f.z * f.z), 3),
            "frame_id": wrench.header.frame_id}


def joint_values_view(msg, what: str) -> dict:
    """sensor_msgs/JointState's effort per joint name -> {name: value}."""
    if not msg.name:
        raise MessageError(f"{what}: no joint names")
    if len(msg.effort) != len(msg.name):
        raise MessageError(f"{what}: {len(msg.name)} names but {len(msg.effort)} values")
    _all_finite(msg.effort, what)
    if len(set(msg.name)) != len(msg.name):
        raise MessageError(f"{what}: repeated joint names")
    return dict(zip(msg.name, finite_list(msg.effort, 4)))


def compliance_view(state) -> dict:
    """ubot5_interfaces/ComplianceState -> mode, flags, deflection and spring force."""
    d, s = state.deflection_m, state.spring_force_n
    _all_finite((d.x, d.y, d.z, s.x, s.y, s.z), "compliance state")
    return {"mode": state.mode, "inputs_fresh": bool(state.inputs_fresh),
            "target_reached": bool(state.target_reached),
            "profile_active": bool(state.profile_active),
            "deflection_m": finite(math.sqrt(d.x * d.x + d.y * d.y + d.z * d.z), 4),
            "spring_force_n": finite(math.sqrt(s.x * s.x + s.y * s.y + s.z * s.z), 3)}


def tare_view(state) -> dict:
    """ubot5_interfaces/TareState -> when and whether the arm was tared."""
    stamp = state.header.stamp.sec + 1e-9 * state.header.stamp.nanosec
    return {"tared": bool(state.joint_names), "stamp_s": finite(stamp, 3),
            "settled": bool(state.settled), "settle_wait_s": finite(state.settle_wait_s, 2)}


def navigator_view(status) -> dict:
    """ubot5_interfaces/NavigatorStatus -> state, bumps, distance [m], elapsed [s]."""
    return {"state": status.state, "bumps": int(status.bumps),
            "distance_m": finite(status.distance_m, 3), "elapsed_s": finite(status.elapsed_s, 2),
            "message": status.message}


def grid_geometry(grid) -> GridGeometry:
    info = grid.info
    o = info.origin
    yaw = yaw_from_quaternion(o.orientation.x, o.orientation.y, o.orientation.z,
                              o.orientation.w)
    return GridGeometry(int(info.width), int(info.height), float(info.resolution),
                        float(o.position.x), float(o.position.y), yaw, grid.header.frame_id)


def grid_view(grid, max_cells: int) -> tuple[GridGeometry, dict]:
    """nav_msgs/OccupancyGrid -> (geometry, page payload)."""
    geometry = grid_geometry(grid)
    return geometry, grid_payload(geometry, np.asarray(grid.data, dtype=np.int16), max_cells)


def potential_view(image, geometry: GridGeometry | None) -> dict:
    """sensor_msgs/Image 32FC1 (row 0 = grid row 0) -> heat-map payload."""
    values = image_32fc1(image.width, image.height, image.step, image.encoding,
                         bool(image.is_bigendian), bytes(image.data))
    return potential_payload(values, geometry)


def path_view(path, grid_frame: str | None, max_points: int) -> dict:
    """nav_msgs/Path -> {"points": [[x, y], ...] [m], "frame_id"}."""
    points = [(p.pose.position.x, p.pose.position.y) for p in path.poses]
    return path_points_view(path.header.frame_id, points, grid_frame, max_points)


def path_points_view(frame_id: str, points_xy, grid_frame: str | None,
                     max_points: int) -> dict:
    """A path's frame and (n, 2) points [m] -> {"points": [[x, y], ...], "frame_id"}."""
    if len(points_xy):
        _check_frame(frame_id, grid_frame, "path")
    return {"points": path_payload(points_xy, max_points), "frame_id": frame_id}


def start_view(point, grid_frame: str | None) -> dict:
    """geometry_msgs/PointStamped -> {"x", "y"} [m]."""
    _all_finite((point.point.x, point.point.y), "start")
    _check_frame(point.header.frame_id, grid_frame, "start")
    return {"x": finite(point.point.x), "y": finite(point.point.y)}


def goals_view(poses, grid_frame: str | None) -> list[list[float]]:
    """geometry_msgs/PoseArray -> [[x, y], ...] [m]."""
    xy = [(p.position.x, p.position.y) for p in poses.poses]
    _all_finite([v for pair in xy for v in pair], "goals")
    if xy:
        _check_frame(poses.header.frame_id, grid_frame, "goals")
    return [[finite(x), finite(y)] for x, y in xy]


def _points(points) -> list[list[float | None]]:
    return [finite_list((p.x, p.y, p.z), 4) for p in points]


def grasp_feedback_row(feedback) -> dict:
    """ubot5_interfaces/Grasp feedback -> one row of Table 6.1."""
    return {"probe": int(feedback.probe), "phase": feedback.phase,
            "theta_1_deg": finite(feedback.theta_1_deg, 2),
            "theta_2_deg": finite(feedback.theta_2_deg, 2),
            "epsilon": finite(feedback.epsilon, 4),
            "contact_points": _points(feedback.contact_points),
            "contact_normals": _points(feedback.contact_normals),
            "force_normals": _points(feedback.force_normals)}


def grasp_result_view(result) -> dict:
    return {"success": bool(result.success), "reason": result.reason,
            "epsilon": finite(result.epsilon, 4), "probes_used": int(result.probes_used),
            "contact_points": _points(result.contact_points),
            "contact_normals": _points(result.contact_normals),
            "lifted_height_m": finite(result.lifted_height_m, 4)}
