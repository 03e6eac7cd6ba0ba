"""ROS 2 node around `HarmonicPlanner`: the maze planner (thesis 5.1-5.2).

Topics (relative names):
  in   odom               nav_msgs/Odometry (sensor QoS): the robot's pose in `grid_frame_id`
  in   contact_events     ubot5_interfaces/ContactEvent (reliable): each inserts an ellipse at
       the contact, transformed into the grid frame with the odometry pose nearest its stamp
       (only events whose `source` is in `contact_sources`, when that is not empty)
  out  planner/grid       nav_msgs/OccupancyGrid (transient local): 0 free (also start and
       goal cells), 100 border or known obstacle, 70 obstacle sensed by a bump
  out  planner/potential  sensor_msgs/Image 32FC1 (transient local), the grid's geometry, row 0
       = grid row 0: log10(1 - u) = log10 phi of the harmonic function (0 at goals, more
       negative farther away; -inf on obstacles and cells with no path to a goal)
  out  planner/path       nav_msgs/Path: the streamline from the robot to a goal, after every
       re-plan and at `path_rate_hz`; empty when there is no path
  out  planner/start      geometry_msgs/PointStamped (transient local)
  out  planner/goals      geometry_msgs/PoseArray (transient local)
  out  planner/map_to_odom  geometry_msgs/TransformStamped (transient local), with
       `border_localization` only: the pose of `grid_frame_id` (odometry) in `map_frame_id`
With `border_localization` the grid is in `map_frame_id` (REP 105 `map`): bumps on the grid's
border correct the odometry (`border_localizer`). Contacts and odometry go into the map with
that correction; the grid, potential and start are published in `map_frame_id`, the path and
the goals in `grid_frame_id`, which the navigator follows by odometry (goals re-published on
each correction).
Services: planner/set_start (SetStart), planner/set_goals (SetGoals), planner/configure_grid
(ConfigureGrid), planner/reset (std_srvs/Trigger: forget sensed obstacles).
"""

from __future__ import annotations

import bisect
import functools
import math
import time

import numpy as np
from geometry_msgs.msg import Point, PointStamped, Pose, PoseArray, PoseStamped, TransformStamped
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger
from ubot5_interfaces.msg import ContactEvent
from ubot5_interfaces.srv import ConfigureGrid, SetGoals, SetStart
from ubot5_node_support.log_throttle import KeyedThrottle
from ubot5_node_support.node_main import run_node
from ubot5_node_support.parameters import ParameterRangeError, declare_described

from ubot5_planner.border_localizer import BorderLocalizer, BorderLocalizerConfig, LocalizerError
from ubot5_planner.bump_obstacles import BumpError, EllipseSizing
from ubot5_planner.contact_sources import ContactSources
from ubot5_planner.harmonic_solver import SolverError
from ubot5_planner.occupancy_grid import GridError, GridGeometry
from ubot5_planner.planner import HarmonicPlanner

LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENT_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE)
PATH_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
_POSE_HISTORY_S = 5.0


class ParameterValueError(ValueError):
    """A parameter out of its documented domain."""


def _yaw(q) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class PlannerNode(Node):
    def __init__(self):
        super().__init__("planner_node")
        p = self._declare_parameters()
        self._p = p
        self._contact_sources = ContactSources(p["contact_sources"])
        try:
            geometry = GridGeometry(p["size_x_m"], p["size_y_m"], p["resolution_m"],
                                    p["origin_x_m"], p["origin_y_m"])
            sizing = EllipseSizing(p["footprint_radius_m"], p["patch_half_length_m"])
            no_path_patch = p["no_path_patch_half_length_m"]
            self.planner = HarmonicPlanner(geometry, sizing,
                                           no_path_patch if no_path_patch >= 0 else None,
                                           p["repeat_growth_m"], p["repeat_growth_max_m"])
            localizer_config = BorderLocalizerConfig(
                enabled=p["border_localization"],
                border_inset_m=p["border_inset_m"],
                match_distance_m=p["border_match_distance_m"])
        except (GridError, BumpError, LocalizerError) as exc:
            raise ParameterValueError(str(exc)) from exc
        self._throttle = KeyedThrottle(2.0)
        self._poses: list[tuple[float, tuple[float, float, float]]] = []
        self._frame = p["grid_frame_id"]
        self._localizer = BorderLocalizer(geometry, localizer_config)
        localizing = localizer_config.enabled
        self._map_frame = p["map_frame_id"] if localizing else self._frame
        self._grid_pub = self.create_publisher(OccupancyGridMsg, "planner/grid", LATCHED_QOS)
        self._potential_pub = self.create_publisher(Image, "planner/potential", LATCHED_QOS)
        self._path_pub = self.create_publisher(Path, "planner/path", PATH_QOS)
        self._start_pub = self.create_publisher(PointStamped, "planner/start", LATCHED_QOS)
        self._goals_pub = self.create_publisher(PoseArray, "planner/goals", LATCHED_QOS)
        self._map_to_odom_pub = (self.create_publisher(
            TransformStamped, "planner/map_to_odom", LATCHED_QOS) if localizing else None)
        self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_sensor_data)
        self.create_subscription(ContactEvent, "contact_events", self._on_contact, EVENT_QOS)
        self.create_service(SetStart, "planner/set_start", self._set_start)
        self.create_service(SetGoals, "planner/set_goals", self._set_goals)
        self.create_service(ConfigureGrid, "planner/configure_grid", self._configure)
        self.create_service(Trigger, "planner/reset", self._reset)
        if math.isfinite(p["goal_x_m"]) and math.isfinite(p["goal_y_m"]):
            try:
                self.planner.set_goals([(p["goal_x_m"], p["goal_y_m"])])
            except GridError as exc:
                raise ParameterValueError(f"goal_x_m / goal_y_m: {exc}") from exc
        if p["path_rate_hz"] > 0:
            self.create_timer(1.0 / p["path_rate_hz"], self._publish_path)
        self._publish_maps()
        self._publish_map_to_odom()
        self.get_logger().info(
            f"planner up: {geometry.nx} x {geometry.ny} cells of {geometry.resolution_m:.3f} m "
            f"in {self._map_frame}, ellipses {sizing.semi_major_m:.2f} x "
            f"{sizing.semi_minor_m:.2f} m"
            + (f", odometry corrected by bumps on the border ({self._map_frame} to "
               f"{self._frame})" if localizing else ""))

    def _declare_parameters(self) -> dict:
        declare = functools.partial(declare_described, self, read_only=True)
        p = {
            "size_x_m": declare("size_x_m", 5.0, "grid extent along x [m]", 0.2, 1000.0),
            "size_y_m": declare("size_y_m", 5.0, "grid extent along y [m]", 0.2, 1000.0),
            "resolution_m": declare("resolution_m", 5.0 / 75, "cell size [m]", 0.001, 10.0),
            "origin_x_m": declare("origin_x_m", -2.5, "x of the grid's lower-left corner in "
                                  "the grid frame [m]", -1e6, 1e6),
            "origin_y_m": declare("origin_y_m", -2.5, "y of the lower-left corner [m]",
                                  -1e6, 1e6),
            "grid_frame_id": declare("grid_frame_id", "odom",
                                     "frame of the odometry and paths, and of the grid "
                                     "without border_localization (REP 105)"),
            "map_frame_id": declare("map_frame_id", "map",
                                    "frame of the grid with border_localization (REP 105)"),
            "border_localization": declare(
                "border_localization", False,
                "correct the odometry by bumps on the grid's border (the maze's outer walls "
                "on the grid's edges): the grid in map_frame_id, planner/map_to_odom"),
            "border_inset_m": declare("border_inset_m", 0.025,
                                      "the border walls' inner face inside the grid's edge "
                                      "(their half-thickness) [m]", 0.0, 10.0),
            "border_match_distance_m": declare(
                "border_match_distance_m", 0.3,
                "a bump this close to the border's inner face (normal within 25 deg of "
                "the face's) counts as on it [m]", 0.001, 10.0),
            "base_frame_id": declare("base_frame_id", "base_link",
                                     "frame of contact events (REP 105)"),
            "footprint_radius_m": declare("footprint_radius_m", 0.27,
                                          "dilation of a bump for the robot's footprint [m]",
                                          0.01, 5.0),
            "patch_half_length_m": declare("patch_half_length_m", 0.25,
                                           "half-length of the wall patch a bump stands for "
                                           "[m]", 0.0, 5.0),
            "no_path_patch_half_length_m": declare(
                "no_path_patch_half_length_m", 0.0,
                "when the bumps leave no path, all are put in again with this patch half-length "
                "and the plan tried once more [m]; at most patch_half_length_m; negative: no "
                "second try", -1.0, 5.0),
            "repeat_growth_m": declare(
                "repeat_growth_m", 0.0,
                "a bump inside the bumps already in the grid goes in with its footprint radius "
                "grown by this over the largest growth of the bumps near it [m]; 0: off",
                0.0, 1.0),
            "repeat_growth_max_m": declare(
                "repeat_growth_max_m", 0.16,
                "the most a repeated bump's footprint radius grows [m]; at least "
                "repeat_growth_m", 0.0, 1.0),
            "goal_x_m": declare("goal_x_m", math.nan,
                                "initial goal x in the grid frame [m] (NaN: none; more goals "
                                "through planner/set_goals)"),
            "goal_y_m": declare("goal_y_m", math.nan, "initial goal y [m] (NaN: none)"),
            "path_rate_hz": declare("path_rate_hz", 2.0,
                                    "streamline from the latest pose this often [Hz]; 0 = only "
                                    "after changes", 0.0, 100.0),
            "contact_sources": declare("contact_sources", "",
                                       "comma-separated ContactEvent sources taken as bumps "
                                       "(e.g. 'deflection': the compliance controller's, as in "
                                       "the maze experiment); empty: every source"),
        }
        if not p["grid_frame_id"] or not p["base_frame_id"]:
            raise ParameterValueError("frame ids must not be empty")
        return p

    def _warn(self, key: str, text: str) -> None:
        admitted = self._throttle.admit(key, text)
        if admitted is not None:
            self.get_logger().warning(admitted)

    # -- inputs ----------------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        pose = msg.pose.pose
        values = (pose.position.x, pose.position.y, _yaw(pose.orientation))
        if not all(math.isfinite(v) for v in values):
            self._warn("odom", "odom with NaN/Inf ignored")
            return
        if msg.header.frame_id and msg.header.frame_id != self._frame:
            self._warn("odom frame", f"odom in frame '{msg.header.frame_id}', expected "
                                     f"'{self._frame}': ignored")
            return
        stamp = _stamp_s(msg.header.stamp)
        if self._poses and stamp < self._poses[-1][0]:
            self._poses.clear()  # the clock went back (simulator reset)
        self._poses.append((stamp, values))
        while self._poses and self._poses[0][0] < stamp - _POSE_HISTORY_S:
            self._poses.pop(0)

    def _pose_at(self, stamp_s: float):
        if not self._poses:
            return None
        stamps = [s for s, _ in self._poses]
        i = bisect.bisect_left(stamps, stamp_s)
        candidates = [j for j in (i - 1, i) if 0 <= j < len(stamps)]
        j = min(candidates, key=lambda k: abs(stamps[k] - stamp_s))
        return self._poses[j][1]

    def _on_contact(self, msg: ContactEvent) -> None:
        if not self._contact_sources.takes(msg.source):
            return
        if msg.header.frame_id and msg.header.frame_id != self._p["base_frame_id"]:
            self._warn("contact frame", f"contact in frame '{msg.header.frame_id}', expected "
                                        f"'{self._p['base_frame_id']}': ignored")
            return
        pose = self._pose_at(_stamp_s(msg.header.stamp))
        if pose is None:
            self._warn("no odom", "contact event before any odometry: ignored")
            return
        point = [msg.contact_point.x, msg.contact_point.y, msg.contact_point.z]
        normal = [msg.contact_normal.x, msg.contact_normal.y, msg.contact_normal.z]
        try:
            self._localize(point, normal, pose)
            growths = self.planner.bump_growths
            added = self.planner.insert_contact(point, normal,
                                                self._localizer.pose_in_map(pose))
        except (BumpError, LocalizerError) as exc:
            self._warn("bump", f"contact not inserted: {exc}")
            return
        grown = (", a repeat: footprint grown" if self.planner.bump_growths != growths else "")
        self.get_logger().info(f"{msg.arm} {msg.source} contact: ellipse inserted ({added} "
                               f"cells{grown})")
        self._changed()

    def _localize(self, point_base, normal_base, pose_odom) -> None:
        correction = self._localizer.observe_contact(point_base, normal_base, pose_odom)
        if correction is None:
            return
        offset = self._localizer.offset_m
        self.get_logger().info(
            f"bump on the border {correction.border}, {correction.miss_m:+.3f} m off its face: "
            f"{self._frame} at ({offset[0]:+.3f}, {offset[1]:+.3f}) m in {self._map_frame}")
        self._publish_map_to_odom()

    # -- services --------------------------------------------------------------------------
    def _set_start(self, request, response):
        try:
            self.planner.set_start(request.start.x, request.start.y)
        except GridError as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success, response.message = True, "start set"
        self._changed()
        return response

    def _set_goals(self, request, response):
        goals = [(g.x, g.y) for g in request.goals]
        try:
            if not all(math.isfinite(v) for g in goals for v in g):
                raise GridError("goals must be finite")
            self.planner.set_goals(goals)
        except GridError as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success, response.message = True, f"{len(goals)} goal(s) set"
        self._changed()
        return response

    def _configure(self, request, response):
        try:
            geometry = GridGeometry(request.size_x_m, request.size_y_m, request.resolution_m,
                                    request.origin_x_m, request.origin_y_m)
        except GridError as exc:
            response.success, response.message = False, str(exc)
            return response
        dropped = self.planner.configure(geometry)
        self._localizer.set_geometry(geometry)
        response.success = True
        response.message = f"grid {geometry.nx} x {geometry.ny}" + (
            f"; dropped {', '.join(dropped)}" if dropped else "")
        self._changed()
        return response

    def _reset(self, request, response):
        self.planner.reset()
        response.success, response.message = True, "sensed obstacles cleared"
        self._changed()
        return response

    # -- outputs ---------------------------------------------------------------------------
    def _changed(self) -> None:
        self._publish_maps()
        self._publish_path()

    def _header(self, msg, frame_id: str | None = None) -> None:
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = frame_id or self._map_frame

    def _publish_map_to_odom(self) -> None:
        if self._map_to_odom_pub is None:
            return
        msg = TransformStamped()
        self._header(msg)
        msg.child_frame_id = self._frame
        msg.transform.translation.x, msg.transform.translation.y = (
            float(v) for v in self._localizer.offset_m)
        msg.transform.rotation.w = 1.0
        self._map_to_odom_pub.publish(msg)

    def _publish_maps(self) -> None:
        g = self.planner.geometry
        grid = OccupancyGridMsg()
        self._header(grid)
        grid.info.map_load_time = grid.header.stamp
        grid.info.resolution = float(g.resolution_m)
        grid.info.width, grid.info.height = g.nx, g.ny
        grid.info.origin.position.x, grid.info.origin.position.y = g.origin_x_m, g.origin_y_m
        grid.info.origin.orientation.w = 1.0
        grid.data = self.planner.grid.occupancy_values().ravel().tolist()
        self._grid_pub.publish(grid)
        start = PointStamped()
        self._header(start)
        if self.planner.grid.start_m is not None:
            start.point.x, start.point.y = self.planner.grid.start_m
            self._start_pub.publish(start)
        self._publish_goals()
        if not self.planner.grid.goals_m:
            return
        try:
            field = self.planner.field()
        except (GridError, SolverError) as exc:
            self._warn("solve", f"no potential: {exc}")
            return
        values = field.potential.log10_phi().astype(np.float32)
        image = Image()
        self._header(image)
        image.height, image.width = values.shape
        image.encoding = "32FC1"
        image.is_bigendian = 0
        image.step = 4 * image.width
        image.data = values.tobytes()
        self._potential_pub.publish(image)

    def _publish_goals(self) -> None:
        """In the odometry's frame, as the navigator checks arrival by odometry."""
        goals = PoseArray()
        self._header(goals, self._frame)
        goals_m = np.asarray(self.planner.grid.goals_m, dtype=float).reshape(-1, 2)
        goals_m = self._localizer.points_in_odom(goals_m)
        for x, y in goals_m:
            pose = Pose()
            pose.position.x, pose.position.y = float(x), float(y)
            pose.orientation.w = 1.0
            goals.poses.append(pose)
        self._goals_pub.publish(goals)

    def _publish_path(self) -> None:
        if not self.planner.grid.goals_m or not self._poses:
            return
        x, y, _ = self._localizer.pose_in_map(self._poses[-1][1])
        try:
            shrinks = self.planner.bump_shrinks
            start, start_cpu = time.perf_counter(), time.process_time()
            plan = self.planner.plan(x, y)
            elapsed = time.perf_counter() - start
            elapsed_cpu = time.process_time() - start_cpu
        except (GridError, SolverError) as exc:
            self._warn("plan", f"no plan: {exc}")
            return
        msg = Path()
        self._header(msg, self._frame)
        path_m = self._localizer.points_in_odom(plan.path_m)
        for px, py in path_m:
            pose = PoseStamped()
            pose.header = msg.header
            pose.pose.position = Point(x=float(px), y=float(py), z=0.0)
            pose.pose.orientation.w = 1.0
            msg.poses.append(pose)
        self._path_pub.publish(msg)
        if self.planner.bump_shrinks != shrinks:
            self.get_logger().info(plan.message)
            self._publish_maps()
        if plan.no_path:
            self._warn("no path", f"no path from ({x:.2f}, {y:.2f}) m: {plan.message}")
        elif elapsed > 0.5:
            self._warn("slow", f"planning took {elapsed * 1e3:.0f} ms ({elapsed_cpu * 1e3:.0f} ms "
                               "CPU)")


def main(args=None) -> None:
    run_node("planner_node", PlannerNode,
             startup_errors=(ParameterValueError, ParameterRangeError), args=args)


if __name__ == "__main__":
    main()
