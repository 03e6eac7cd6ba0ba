"""ROS 2 node around `Navigator`: crosses the maze along the planner node's streamline.

Topics (relative names):
  in   odom               nav_msgs/Odometry (sensor QoS): pose in the grid frame
  in   contact_events     ubot5_interfaces/ContactEvent: a bump (stop, back up, wait for the
       planner's new path, go on); the planner node inserts the obstacle from the same event
       (only events whose `source` is in `contact_sources`, when that is not empty)
  in   planner/path       nav_msgs/Path: the streamline to follow
  in   planner/goals      geometry_msgs/PoseArray (transient local): arrival check
  in   {left,right}_arm/compliance_state  ubot5_interfaces/ComplianceState (sensor QoS; only
       with `stall_attribution_n` or `side_touch_force_n` > 0): each compliant arm's sensed
       force, to put a stall at the end-effector whose force changed, and to hold turns away
       from a side whose sphere was pressed from outside
  out  cmd_vel            geometry_msgs/Twist (reliable): body twist, at `control_rate_hz`
  out  navigator/status   ubot5_interfaces/NavigatorStatus: on change and at 2 Hz
  out  joint_position_commands  sensor_msgs/JointState: the bumper posture on start
  out  {left,right}_arm/equilibrium_target  geometry_msgs/PointStamped (reliable, base frame):
       the compliant arms' lateral sweep across the body front while exploring
       (`arm_sweep`; `sweep_period_s` 0: none)
Services: navigator/start, navigator/stop (std_srvs/Trigger). With `rearm_contacts` it calls
the compliance controller's `rearm_contacts` (std_srvs/Trigger) each time it drives on after
a re-plan (an arm resting off its equilibrium after a bump then senses the next wall from
where it rests). On start the arms go to the
bumper posture (ubot5_force/config/bumper_posture.yaml) and, with `use_compliance`, the
compliance controller's `{arm}/set_control_mode` is asked for "compliant" (skipped with a
warning when that service is not there: contacts then come from the force estimator).

Single-threaded: the service clients belong to a hidden companion node,
`_navigator_node_companion` (ubot5_node_support.companion_node), whose thread completes the
futures `navigator/start` waits for. (On rclpy's multi-threaded executor the odometry fell
behind the control timer: a robot driving at 0.2 m/s was taken for a drive stall.)
"""

from __future__ import annotations

import functools
import math
import time
from pathlib import Path as FilePath

import yaml
from geometry_msgs.msg import PointStamped, PoseArray, Twist
from nav_msgs.msg import Odometry, Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from ubot5_interfaces.msg import ComplianceState, ContactEvent, NavigatorStatus
from ubot5_interfaces.srv import SetControlMode
from ubot5_node_support.companion_node import CompanionNode
from ubot5_node_support.log_throttle import KeyedThrottle
from ubot5_node_support.node_main import run_node
from ubot5_node_support.parameters import ParameterRangeError, declare_described

from ubot5_planner.arm_sweep import ArmSweep, ArmSweepConfig, ArmSweepError
from ubot5_planner.contact_sources import ContactSources
from ubot5_planner.navigator import Navigator, NavigatorConfig, NavigatorError
from ubot5_planner.streamline_guide import PathGuide

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
STALL_SOURCE = "stall"  # contact events this node sends for its stall bumps
EVENT_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE)
PATH_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)


class ParameterValueError(ValueError):
    """A parameter out of its documented domain."""


def _yaw(q) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def _bumper_posture(path_text: str) -> tuple[dict, dict]:
    """Joint name -> [rad] and arm -> end-effector position in it (base frame) [m]."""
    if path_text:
        path = FilePath(path_text)
    else:
        from ament_index_python.packages import get_package_share_directory

        path = FilePath(get_package_share_directory("ubot5_force")) / "config" / \
            "bumper_posture.yaml"
    data = yaml.safe_load(path.read_text())["bumper_posture"]
    positions = {arm: [float(v) for v in data["end_effector_xyz_m"][arm]]
                 for arm in ("left", "right")}
    return dict(zip(data["joint_names"], data["positions_rad"])), positions


class NavigatorNode(Node):
    def __init__(self):
        super().__init__("navigator_node")
        p = self._declare_parameters()
        self._p = p
        self._contact_sources = ContactSources(p["contact_sources"])
        try:
            config = NavigatorConfig(
                cruise_speed_m_s=p["cruise_speed_m_s"], turn_gain_per_s=p["turn_gain_per_s"],
                explore_speed_m_s=p["explore_speed_m_s"], driven_ahead_m=p["driven_ahead_m"],
                explore_turn_rate_rad_s=p["explore_turn_rate_rad_s"],
                explore_min_turn_radius_m=p["explore_min_turn_radius_m"],
                side_touch_force_n=p["side_touch_force_n"],
                side_touch_clear_m=p["side_touch_clear_m"],
                side_touch_slide_window_s=p["side_touch_slide_window_s"],
                driven_tolerance_m=p["driven_tolerance_m"],
                max_turn_rate_rad_s=p["max_turn_rate_rad_s"],
                turn_in_place_rad=p["turn_in_place_rad"], resume_drive_rad=p["resume_drive_rad"],
                turn_in_place_rate_rad_s=p["turn_in_place_rate_rad_s"],
                turn_commit_rad=p["turn_commit_rad"],
                turn_stall_s=p["turn_stall_s"], turn_stall_rad=p["turn_stall_rad"],
                linear_accel_m_s2=p["linear_accel_m_s2"], backup_distance_m=p["backup_distance_m"],
                backup_speed_m_s=p["backup_speed_m_s"], turn_clearance_m=p["turn_clearance_m"],
                max_backup_distance_m=p["max_backup_distance_m"],
                backup_stall_s=p["backup_stall_s"], drive_stall_s=p["drive_stall_s"],
                stall_attribution_n=p["stall_attribution_n"],
                backup_turn_gain_per_s=p["backup_turn_gain_per_s"],
                backup_max_turn_rate_rad_s=p["backup_max_turn_rate_rad_s"],
                approach_speed_m_s=p["approach_speed_m_s"],
                approach_distance_m=p["approach_distance_m"])
            self.guide = PathGuide(p["lookahead_m"], p["goal_tolerance_m"])
        except (NavigatorError, ValueError) as exc:
            raise ParameterValueError(str(exc)) from exc
        try:
            self._posture, end_effectors = _bumper_posture(p["bumper_posture_file"])
        except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError, LookupError) as exc:
            raise ParameterValueError(f"bumper posture: {exc}") from exc
        try:
            self._sweep_config = ArmSweepConfig(p["sweep_period_s"], p["sweep_inner_y_m"],
                                                p["sweep_outer_y_m"], p["sweep_ahead_x_m"],
                                                p["sweep_reversal_s"])
            self._end_effectors = end_effectors
            self._sweep = ArmSweep(end_effectors, self._sweep_config)
        except ArmSweepError as exc:
            raise ParameterValueError(f"arm sweep: {exc}") from exc
        self._config = config
        self.navigator = Navigator(self.guide, config)
        self._throttle = KeyedThrottle(2.0)
        self._pose = None
        self._running = False
        self._last_state = None
        self._cmd_pub = self.create_publisher(Twist, "cmd_vel", COMMAND_QOS)
        self._contact_pub = self.create_publisher(ContactEvent, "contact_events", EVENT_QOS)
        self._status_pub = self.create_publisher(NavigatorStatus, "navigator/status", 10)
        self._posture_pub = self.create_publisher(JointState, "joint_position_commands",
                                                  COMMAND_QOS)
        self._equilibrium_pubs = {
            arm: self.create_publisher(PointStamped, f"{arm}_arm/equilibrium_target",
                                       COMMAND_QOS) for arm in ("left", "right")}
        self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_sensor_data)
        self.create_subscription(ContactEvent, "contact_events", self._on_contact, EVENT_QOS)
        self.create_subscription(Path, "planner/path", self._on_path, PATH_QOS)
        self.create_subscription(PoseArray, "planner/goals", self._on_goals, LATCHED_QOS)
        if config.stall_attribution_n > 0 or config.side_touch_force_n > 0:
            for arm in ("left", "right"):
                self.create_subscription(ComplianceState, f"{arm}_arm/compliance_state",
                                         self._on_compliance_state, qos_profile_sensor_data)
        self.create_service(Trigger, "navigator/start", self._start)
        self.create_service(Trigger, "navigator/stop", self._stop)
        # The clients' responses come in on the companion's thread: `_start` waits for them.
        self._companion = CompanionNode(self)
        self._mode_clients = {arm: self._companion.client(SetControlMode,
                                                          f"{arm}_arm/set_control_mode")
                              for arm in ("left", "right")}
        self._rearm_client = (self._companion.client(Trigger, "rearm_contacts")
                              if p["rearm_contacts"] else None)
        self._companion.start()
        self.create_timer(1.0 / p["control_rate_hz"], self._control)
        self.create_timer(0.5, self._publish_status)
        self.get_logger().info(
            f"navigator up: {config.explore_speed_m_s:.3g} m/s exploring, "
            f"{config.cruise_speed_m_s:.2f} m/s where driven before, turn in place beyond "
            f"{math.degrees(config.turn_in_place_rad):.0f} deg, back up "
            f"{config.backup_distance_m:.2f} m on a bump")

    def destroy_node(self):
        self._companion.stop()
        return super().destroy_node()

    def _declare_parameters(self) -> dict:
        declare = functools.partial(declare_described, self, read_only=True)
        d = NavigatorConfig()
        return {
            "cruise_speed_m_s": declare("cruise_speed_m_s", d.cruise_speed_m_s,
                                        "speed along the streamline where the way ahead "
                                        "was driven before [m/s]", 0.01, 2.0),
            "explore_speed_m_s": declare("explore_speed_m_s", d.explore_speed_m_s,
                                         "speed where it was not (a bump may come: the "
                                         "impact force grows with it) [m/s]", 0.001, 2.0),
            "explore_turn_rate_rad_s": declare("explore_turn_rate_rad_s",
                                               d.explore_turn_rate_rad_s,
                                               "turn rate limit while driving where the way "
                                               "is new [rad/s]", 0.01, 5.0),
            "explore_min_turn_radius_m": declare("explore_min_turn_radius_m",
                                                 d.explore_min_turn_radius_m,
                                                 "where the way is new, no tighter a curve "
                                                 "than this: turn rate <= speed / radius "
                                                 "(0: off) [m]",
                                                 0.0, 100.0),
            "side_touch_force_n": declare(
                "side_touch_force_n", d.side_touch_force_n,
                "while exploring, a sphere pressed from its outer side by at least this much "
                "(the sensed force's part toward the centre line, at least its part along x; "
                "the compliance controller's {arm}_arm/compliance_state) forbids turns toward "
                "that side for side_touch_clear_m of forward travel (0: off) [N]", 0.0, 50.0),
            "side_touch_clear_m": declare(
                "side_touch_clear_m", d.side_touch_clear_m,
                "see side_touch_force_n: the forward travel that ends it [m]", 0.01, 5.0),
            "side_touch_slide_window_s": declare(
                "side_touch_slide_window_s", d.side_touch_slide_window_s,
                "see side_touch_force_n: a sphere that slid along what it touches over this "
                "window counts only the force's part across the slide (friction of a wall "
                "ahead is no side push; 0: the force as sensed) [s]", 0.0, 5.0),
            "driven_ahead_m": declare("driven_ahead_m", d.driven_ahead_m,
                                      "the way ahead checked against the path driven "
                                      "(0: always cruise) [m]", 0.0, 5.0),
            "driven_tolerance_m": declare("driven_tolerance_m", d.driven_tolerance_m,
                                          "a point ahead counts as driven within this of the "
                                          "path driven [m]", 0.0, 1.0),
            "turn_gain_per_s": declare("turn_gain_per_s", d.turn_gain_per_s,
                                       "turn rate per heading error [1/s]", 0.0, 20.0),
            "max_turn_rate_rad_s": declare("max_turn_rate_rad_s", d.max_turn_rate_rad_s,
                                           "turn rate limit while driving [rad/s]", 0.0, 5.0),
            "turn_in_place_rad": declare("turn_in_place_rad", d.turn_in_place_rad,
                                         "turn in place beyond this heading error [rad]",
                                         0.01, math.pi),
            "resume_drive_rad": declare("resume_drive_rad", d.resume_drive_rad,
                                        "drive again below this heading error [rad]",
                                        0.0, math.pi),
            "turn_in_place_rate_rad_s": declare("turn_in_place_rate_rad_s",
                                                d.turn_in_place_rate_rad_s,
                                                "constant turn rate in place [rad/s]", 0.01, 5.0),
            "turn_commit_rad": declare("turn_commit_rad", d.turn_commit_rad,
                                       "turning in place keeps the direction it began in "
                                       "while the heading error is above this [rad]",
                                       0.0, math.pi),
            "turn_stall_s": declare("turn_stall_s", d.turn_stall_s,
                                    "turning in place that gains < turn_stall_rad in this "
                                    "long is blocked: turn the other way, then back up "
                                    "(0: off) [s]", 0.0, 60.0),
            "turn_stall_rad": declare("turn_stall_rad", d.turn_stall_rad,
                                      "yaw a turn in place must gain in turn_stall_s [rad]",
                                      0.001, 1.0),
            "linear_accel_m_s2": declare("linear_accel_m_s2", d.linear_accel_m_s2,
                                         "speed reference ramp [m/s^2]", 0.01, 10.0),
            "backup_distance_m": declare("backup_distance_m", d.backup_distance_m,
                                         "reverse this far after a bump [m]", 0.0, 2.0),
            "backup_speed_m_s": declare("backup_speed_m_s", d.backup_speed_m_s,
                                        "reversing speed [m/s]", 0.01, 1.0),
            "turn_clearance_m": declare("turn_clearance_m", d.turn_clearance_m,
                                        "after a bump, back up (beyond backup_distance_m) "
                                        "until every wall felt is this far from the centre "
                                        "(turning in place sweeps 0.28 m) [m]", 0.0, 2.0),
            "max_backup_distance_m": declare("max_backup_distance_m", d.max_backup_distance_m,
                                             "never reverse further than this [m]", 0.0, 3.0),
            "backup_turn_gain_per_s": declare("backup_turn_gain_per_s",
                                              d.backup_turn_gain_per_s,
                                              "turn towards downhill while reversing (0: "
                                              "straight back over the strip just driven) "
                                              "[1/s]", 0.0, 20.0),
            "backup_max_turn_rate_rad_s": declare(
                "backup_max_turn_rate_rad_s", d.backup_max_turn_rate_rad_s,
                "turn rate limit while reversing (the arms and rear corners sweep); where the "
                "path driven turns more than turn_in_place_rad it turns in place [rad/s]",
                0.0, 5.0),
            "backup_stall_s": declare("backup_stall_s", d.backup_stall_s,
                                      "stop reversing when it gains < 1 cm in this long "
                                      "(blocked behind) [s]", 0.1, 60.0),
            "base_frame_id": declare("base_frame_id", "base_link",
                                     "frame of the stall contact events sent"),
            "drive_stall_s": declare("drive_stall_s", d.drive_stall_s,
                                     "driving that gains < 1 cm in this long is a bump "
                                     "(blocked where no end-effector feels it; sent as a "
                                     "contact event of source 'stall'; 0: off) [s]", 0.0, 60.0),
            "stall_attribution_n": declare(
                "stall_attribution_n", d.stall_attribution_n,
                "a stall goes to the end-effector whose sensed force (the compliance "
                "controller's {arm}_arm/compliance_state) changed at least this much over the "
                "stall, along the change; else ahead of the centre (0: off) [N]", 0.0, 50.0),
            "approach_speed_m_s": declare("approach_speed_m_s", d.approach_speed_m_s,
                                          "speed within approach_distance_m of a wall felt "
                                          "before (>= cruise: no slow-down) [m/s]", 0.01, 2.0),
            "approach_distance_m": declare("approach_distance_m", d.approach_distance_m,
                                           "see approach_speed_m_s [m]", 0.0, 5.0),
            "lookahead_m": declare("lookahead_m", 0.2,
                                   "head for the path point this far ahead [m]", 0.01, 5.0),
            "goal_tolerance_m": declare("goal_tolerance_m", 0.15,
                                        "arrived within this distance of a goal [m]", 0.01, 5.0),
            "control_rate_hz": declare("control_rate_hz", 50.0, "cmd_vel rate [Hz]",
                                       1.0, 500.0),
            "use_compliance": declare("use_compliance", True,
                                      "ask the compliance controller for compliant arms"),
            "bumper_posture_file": declare("bumper_posture_file", "",
                                           "bumper posture YAML (empty: ubot5_force's)"),
            "service_timeout_s": declare("service_timeout_s", 2.0,
                                         "wait this long for the compliance services [s]",
                                         0.0, 60.0),
            "sweep_period_s": declare("sweep_period_s", ArmSweepConfig().period_s,
                                      "period of the compliant arms' lateral sweep across "
                                      "the body front while exploring (0: none) [s]",
                                      0.0, 60.0),
            "sweep_inner_y_m": declare("sweep_inner_y_m", ArmSweepConfig().inner_y_m,
                                       "sweep: innermost end-effector centre from the centre "
                                       "line [m]", 0.0, 0.5),
            "sweep_outer_y_m": declare("sweep_outer_y_m", ArmSweepConfig().outer_y_m,
                                       "sweep: outermost end-effector centre from the centre "
                                       "line [m]", 0.0, 0.5),
            "sweep_ahead_x_m": declare("sweep_ahead_x_m", ArmSweepConfig().ahead_x_m,
                                       "sweep: end-effector centres this far ahead of "
                                       "base_link while sweeping (0: the posture's) [m]",
                                       0.0, 0.5),
            "sweep_reversal_s": declare("sweep_reversal_s", ArmSweepConfig().reversal_s,
                                        "sweep: 0, a cosine; > 0, constant speed across and "
                                        "a reversal of this long at each end (at most half "
                                        "the period) [s]", 0.0, 30.0),
            "contact_sources": declare("contact_sources", "",
                                       "comma-separated ContactEvent sources taken as bumps "
                                       "(e.g. 'deflection': the compliance controller's, as in "
                                       "the maze experiment); empty: every source"),
            "rearm_contacts": declare("rearm_contacts", False,
                                      "call the compliance controller's rearm_contacts "
                                      "(std_srvs/Trigger) after each re-plan"),
        }

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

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
        self._pose = values

    def _on_path(self, msg: Path) -> None:
        points = [(p.pose.position.x, p.pose.position.y) for p in msg.poses]
        try:
            self.guide.set_path(points, msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        except ValueError as exc:
            self._warn("path", f"path ignored: {exc}")

    def _on_goals(self, msg: PoseArray) -> None:
        self.guide.set_goals([(p.position.x, p.position.y) for p in msg.poses])

    def _on_compliance_state(self, msg: ComplianceState) -> None:
        """A compliant arm's sensed force (minus the spring force) for the stall attribution
        and the side guard."""
        if not self._running or msg.mode != "compliant" or msg.arm not in ("left", "right"):
            return
        f, c = msg.spring_force_n, msg.endpoint_position
        try:
            self.navigator.on_sensed_force(msg.arm, self._now(), [-f.x, -f.y, -f.z],
                                           [c.x, c.y, c.z])
        except NavigatorError as exc:
            self._warn("sensed", f"compliance state ignored: {exc}")

    def _on_contact(self, msg: ContactEvent) -> None:
        if self._pose is None or not self._running:
            return
        if msg.source == STALL_SOURCE or not self._contact_sources.takes(msg.source):
            return
        point = [msg.contact_point.x, msg.contact_point.y, msg.contact_point.z]
        normal = [msg.contact_normal.x, msg.contact_normal.y, msg.contact_normal.z]
        if not all(math.isfinite(v) for v in point + normal):
            self._warn("contact", "contact event with NaN/Inf ignored")
            return
        if self.navigator.on_contact(point, normal, self._pose, msg.arm):
            self.get_logger().info(f"bump at the {msg.arm} end-effector: stopping")
            self._publish_status()

    # -- services --------------------------------------------------------------------------
    def _start(self, request, response):
        if self._pose is None:
            response.success, response.message = False, "no odometry yet"
            return response
        names = list(self._posture)
        self._posture_pub.publish(JointState(name=names,
                                             position=[self._posture[n] for n in names]))
        notes = []
        if self._p["use_compliance"]:
            notes += self._request_compliance()
        try:
            self.navigator = Navigator(self.guide, self._config)
            self.navigator.start(self._now(), self._pose)
            self._sweep = ArmSweep(self._end_effectors, self._sweep_config)
        except NavigatorError as exc:
            response.success, response.message = False, str(exc)
            return response
        self._running = True
        response.success = True
        response.message = "; ".join(["navigating"] + notes)
        self._publish_status()
        return response

    def _request_compliance(self) -> list[str]:
        notes = []
        for arm, client in self._mode_clients.items():
            if not client.wait_for_service(timeout_sec=self._p["service_timeout_s"]):
                notes.append(f"no {arm}_arm/set_control_mode: arms hold the posture")
                self._warn("compliance", notes[-1])
                continue
            future = client.call_async(SetControlMode.Request(mode="compliant"))
            deadline = time.monotonic() + self._p["service_timeout_s"]
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.02)  # the companion's thread completes the future
            if not future.done() or not future.result().success:
                notes.append(f"{arm} arm not compliant")
        return notes

    def _stop(self, request, response):
        self.navigator.stop(self._now())
        self._running = False
        self._cmd_pub.publish(Twist())
        response.success, response.message = True, "stopped"
        self._publish_status()
        return response

    # -- outputs ---------------------------------------------------------------------------
    def _control(self) -> None:
        if not self._running or self._pose is None:
            return
        try:
            out = self.navigator.update(self._now(), self._pose)
        except NavigatorError as exc:
            self._warn("update", f"navigator: {exc}")
            return
        twist = Twist()
        twist.linear.x, twist.angular.z = out.linear_m_s, out.angular_rad_s
        self._cmd_pub.publish(twist)
        if self._sweep_config.enabled:
            self._publish_sweep(out.exploring)
        if out.replanned and self._rearm_client is not None:
            self._rearm_contacts()
        if self.navigator.stall_contact is not None:
            self._publish_stall(self.navigator.stall_contact)
            self.navigator.stall_contact = None
        if out.state != self._last_state:
            self._publish_status()
            if out.state in ("arrived", "no_path"):
                self.get_logger().info(f"navigator: {out.state} ({out.message})")

    def _rearm_contacts(self) -> None:
        if not self._rearm_client.service_is_ready():
            self._warn("rearm", "rearm_contacts: the compliance controller's service is not "
                                "there; contacts not re-armed")
            return
        self._rearm_client.call_async(Trigger.Request())

    def _publish_sweep(self, exploring: bool) -> None:
        """The arms' equilibrium targets: swept while exploring, else held (sent on change)."""
        try:
            targets = self._sweep.new_targets(self._now(), exploring)
        except ArmSweepError as exc:
            self._warn("sweep", f"arm sweep: {exc}")
            return
        for arm, target in targets.items():
            msg = PointStamped()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = self._p["base_frame_id"]
            msg.point.x, msg.point.y, msg.point.z = (float(v) for v in target)
            self._equilibrium_pubs[arm].publish(msg)

    def _publish_stall(self, contact) -> None:
        """A stall bump as a contact event (source "stall"), for the planner node to insert."""
        event = ContactEvent()
        event.header.stamp = self.get_clock().now().to_msg()
        event.header.frame_id = self._p["base_frame_id"]
        event.arm, event.source = contact.arm, STALL_SOURCE
        p, n = contact.point_base_m, contact.normal_base
        event.contact_point.x, event.contact_point.y, event.contact_point.z = (float(v) for v in p)
        event.contact_normal.x, event.contact_normal.y, event.contact_normal.z = (
            float(v) for v in n)
        self._contact_pub.publish(event)
        self.get_logger().info("blocked ahead where no end-effector felt it: a stall bump")

    def _publish_status(self) -> None:
        nav = self.navigator
        msg = NavigatorStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.state = nav.state
        msg.bumps = nav.stats.bumps
        msg.distance_m = float(nav.stats.distance_m)
        msg.elapsed_s = float(nav.stats.elapsed_s)
        msg.message = nav.message
        self._status_pub.publish(msg)
        self._last_state = nav.state


def main(args=None) -> None:
    run_node("navigator_node", NavigatorNode,
             make_executor=lambda node: SingleThreadedExecutor(),
             startup_errors=(ParameterValueError, ParameterRangeError), args=args)


if __name__ == "__main__":
    main()
