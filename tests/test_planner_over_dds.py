"""The planner and navigator nodes over DDS.

A kinematic stand-in robot in the test (unicycle integrating /cmd_vel, publishing /odom, and a
ContactEvent when its end-effector line reaches a wall) crosses a small maze through the
planner and navigator nodes: goals and start by service, bumps inserted by the planner from
contact_events, the navigator stopping, backing up and going around. The full physics loop
(simulator, compliance, estimator) is the maze experiment's job (in-process).
"""

import math
import threading
import time

import numpy as np
import pytest
from conftest import ROOT, NodeProcess
from geometry_msgs.msg import Point, PointStamped, Pose, PoseArray, PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger
from ubot5_interfaces.msg import ContactEvent, NavigatorStatus
from ubot5_interfaces.srv import ConfigureGrid, SetGoals, SetStart
from ubot5_planner.occupancy_grid import OCCUPANCY_SENSED

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
ROS2 = ROOT / "scripts" / "bin" / "ros2"
WALL_X = 0.6  # a wall across x = 0.6 m for y < WALL_END_Y: the way to the goal is round its end
WALL_END_Y = 0.4
GOAL = (1.6, 0.0)


class StandIn:
    """Unicycle robot: integrates /cmd_vel at 50 Hz, publishes /odom, bumps the wall."""

    def __init__(self, probe):
        self.probe = probe
        self.pose = [0.0, 0.0, 0.0]
        self.twist = (0.0, 0.0)
        self.bumps = 0
        self.touching = False
        self.odom_pub = probe.publisher(Odometry, "/odom", 10)
        self.event_pub = probe.publisher(ContactEvent, "/contact_events", RELIABLE)
        probe.node.create_subscription(Twist, "/cmd_vel", self._on_cmd, RELIABLE)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _on_cmd(self, msg):
        self.twist = (msg.linear.x, msg.angular.z)

    def _loop(self):
        dt = 0.02
        while not self._stop.is_set():
            v, w = self.twist
            x, y, yaw = self.pose
            yaw += w * dt
            nx, ny = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt
            ee = (nx + 0.19 * math.cos(yaw), ny + 0.19 * math.sin(yaw))
            ee_before = x + 0.19 * math.cos(yaw)
            if ee[0] >= WALL_X and ee[1] < WALL_END_Y and x < WALL_X and ee[0] > ee_before:
                nx, ny = x, y  # the wall stops it going further
                if not self.touching:
                    self._bump(yaw, ee)
                self.touching = True
            else:
                self.touching = False
            self.pose = [nx, ny, yaw]
            msg = Odometry()
            msg.header.stamp = self.probe.node.get_clock().now().to_msg()
            msg.header.frame_id = "odom"
            msg.pose.pose.position.x, msg.pose.pose.position.y = nx, ny
            msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = (math.sin(yaw / 2),
                                                                        math.cos(yaw / 2))
            self.odom_pub.publish(msg)
            time.sleep(dt)

    def _bump(self, yaw, ee):
        self.bumps += 1
        event = ContactEvent()
        event.header.stamp = self.probe.node.get_clock().now().to_msg()
        event.header.frame_id = "base_link"
        event.arm, event.source = "right", "deflection"
        c, s = math.cos(-yaw), math.sin(-yaw)
        n_world = (-1.0, 0.0)  # the wall pushes back along -x
        event.contact_point.x, event.contact_point.y, event.contact_point.z = 0.19, 0.0, 0.3
        event.contact_normal.x = c * n_world[0] - s * n_world[1]
        event.contact_normal.y = s * n_world[0] + c * n_world[1]
        event.force_magnitude_n = 4.0
        self.event_pub.publish(event)

    def close(self):
        self._stop.set()
        self._thread.join(timeout=2.0)


@pytest.fixture(scope="module")
def nodes(probe):
    planner = NodeProcess(ROS2, "run", "ubot5_planner", "planner_node", "--ros-args",
                          "-p", "size_x_m:=4.0", "-p", "size_y_m:=4.0", "-p",
                          "resolution_m:=0.05", "-p", "origin_x_m:=-1.0", "-p",
                          "origin_y_m:=-2.0", "-p", "path_rate_hz:=4.0", log_name="planner")
    # The node graph's plumbing at the old full speed everywhere (the exploring slow-down is
    # the navigator core's, tested in ubot5_planner/test, and runs in test_maze_over_dds).
    navigator = NodeProcess(ROS2, "run", "ubot5_planner", "navigator_node", "--ros-args",
                            "-p", "use_compliance:=false", "-p", "explore_speed_m_s:=0.2",
                            "-p", "explore_turn_rate_rad_s:=0.8",
                            "-p", "turn_in_place_rate_rad_s:=0.6", "-p", "sweep_period_s:=4.0",
                            log_name="navigator")
    probe.subscribe(OccupancyGrid, "/planner/grid", qos=LATCHED)
    probe.subscribe(Image, "/planner/potential", qos=LATCHED)
    probe.subscribe(Path, "/planner/path", qos=RELIABLE)
    probe.subscribe(PoseArray, "/planner/goals", qos=LATCHED)
    probe.subscribe(NavigatorStatus, "/navigator/status", qos=10)
    for arm in ("left", "right"):
        probe.subscribe(PointStamped, f"/{arm}_arm/equilibrium_target", qos=RELIABLE)
    try:
        probe.wait_for("/planner/grid", timeout_s=30.0)
    except AssertionError:
        planner.stop()
        navigator.stop()
        raise AssertionError("no planner/grid:\n" + planner.output()) from None
    robot = StandIn(probe)
    yield planner, navigator, robot
    robot.close()
    planner.stop()
    navigator.stop()


def _grid(msg):
    return np.array(msg.data, dtype=np.int8).reshape(msg.info.height, msg.info.width)


def test_services_grid_potential_and_path(probe, nodes):
    planner, _, _ = nodes
    bad = probe.call(SetGoals, "/planner/set_goals", SetGoals.Request(goals=[Point(x=9.0)]))
    assert not bad.success and "outside" in bad.message
    empty = probe.call(SetGoals, "/planner/set_goals", SetGoals.Request(goals=[]))
    assert not empty.success
    nan_start = probe.call(SetStart, "/planner/set_start",
                           SetStart.Request(start=Point(x=float("nan"), y=0.0)))
    assert not nan_start.success
    probe.clear("/planner/potential")
    ok = probe.call(SetGoals, "/planner/set_goals",
                    SetGoals.Request(goals=[Point(x=GOAL[0], y=GOAL[1])]))
    assert ok.success, ok.message
    assert probe.call(SetStart, "/planner/set_start",
                      SetStart.Request(start=Point(x=0.0, y=0.0))).success
    grid = probe.wait_for("/planner/grid")[-1]
    assert (grid.info.width, grid.info.height) == (80, 80)
    assert grid.header.frame_id == "odom"
    cells = _grid(grid)
    assert cells[0].tolist() == [100] * 80 and (cells[1:-1, 1:-1] == 0).all()
    image = probe.wait_for("/planner/potential")[-1]
    values = np.frombuffer(bytes(image.data), dtype=np.float32).reshape(80, 80)
    assert image.encoding == "32FC1"
    assert not np.isnan(values).any()
    goal_cell = (int((GOAL[1] + 2.0) / 0.05), int((GOAL[0] + 1.0) / 0.05))
    assert values[goal_cell] == 0.0 and np.isneginf(values[0, 0])
    probe.clear("/planner/path")
    path = probe.wait_for("/planner/path", timeout_s=10.0)[-1]
    end = path.poses[-1].pose.position
    assert math.hypot(end.x - GOAL[0], end.y - GOAL[1]) < 0.1
    # a bad grid is refused, a good one applied (and the goal kept)
    bad = probe.call(ConfigureGrid, "/planner/configure_grid",
                     ConfigureGrid.Request(size_x_m=4.0, size_y_m=4.0, resolution_m=-1.0))
    assert not bad.success
    assert "planner up" in planner.output()


def test_maze_crossed_through_the_nodes(probe, nodes):
    _, navigator, robot = nodes
    assert probe.call(SetGoals, "/planner/set_goals",
                      SetGoals.Request(goals=[Point(x=GOAL[0], y=GOAL[1])])).success
    assert probe.call(Trigger, "/planner/reset", Trigger.Request()).success
    time.sleep(0.5)
    start = probe.call(Trigger, "/navigator/start", Trigger.Request())
    assert start.success, start.message
    deadline = time.monotonic() + 60.0  # ~20 s on an idle machine
    states = set()
    while time.monotonic() < deadline:
        msgs = probe.messages("/navigator/status")
        states |= {m.state for m in msgs}
        if msgs and msgs[-1].state in ("arrived", "no_path"):
            break
        time.sleep(0.2)
    final = probe.messages("/navigator/status")[-1]
    assert final.state == "arrived", (states, final.message, navigator.output()[-3000:])
    assert robot.bumps >= 1 and final.bumps >= 1
    assert {"backing_up", "driving"} <= states
    assert math.hypot(robot.pose[0] - GOAL[0], robot.pose[1] - GOAL[1]) < 0.3
    sensed = _grid(probe.messages("/planner/grid")[-1])
    assert (sensed == 70).sum() > 10  # the bump went into the map
    # while exploring the arms swept sideways across the body front (antiphase)
    for arm, sign in (("left", 1.0), ("right", -1.0)):
        targets = probe.messages(f"/{arm}_arm/equilibrium_target")
        ys = [sign * m.point.y for m in targets]
        assert len(targets) > 20 and min(ys) < 0.06 and max(ys) > 0.17, (arm, len(ys))
        assert {m.header.frame_id for m in targets} == {"base_link"}
    assert probe.call(Trigger, "/navigator/stop", Trigger.Request()).success


def _contact(probe, normal_base, stamp=None) -> ContactEvent:
    event = ContactEvent()
    event.header.stamp = stamp or probe.node.get_clock().now().to_msg()
    event.header.frame_id = "base_link"
    event.arm, event.source = "left", "deflection"
    event.contact_point.x, event.contact_point.y, event.contact_point.z = 0.19, 0.0, 0.3
    event.contact_normal.x, event.contact_normal.y = normal_base
    event.force_magnitude_n = 4.0
    return event


def _publish_for_a_second(probe, odom_pub, odom: Odometry) -> None:
    """`odom` at 10 Hz for 1 s, stamped now: the planner's pose history."""
    for _ in range(10):
        odom.header.stamp = probe.node.get_clock().now().to_msg()
        odom_pub.publish(odom)
        time.sleep(0.1)


def _namespaced_planner(ns: str, parameter: str) -> NodeProcess:
    """A planner node in `ns` on the 4 m x 4 m test grid with GOAL, and one more
    `name:=value` parameter."""
    return NodeProcess(ROS2, "run", "ubot5_planner", "planner_node", "--ros-args",
                       "-r", f"__ns:={ns}", "-p", "size_x_m:=4.0", "-p", "size_y_m:=4.0",
                       "-p", "resolution_m:=0.05", "-p", "origin_x_m:=-1.0",
                       "-p", "origin_y_m:=-2.0", "-p", f"goal_x_m:={GOAL[0]}",
                       "-p", f"goal_y_m:={GOAL[1]}", "-p", parameter,
                       log_name=f"planner_{ns.strip('/')}")


def test_a_bump_on_the_border_corrects_the_odometry(probe):
    """The robot at (-0.6, 0) m by odometry, facing -x, bumps the x_min border (its face at
    -1.0 + 0.025 m): the contact at -0.79 m by odometry says the odometry is 0.185 m off."""
    from geometry_msgs.msg import TransformStamped

    ns = "/localizing"
    planner = _namespaced_planner(ns, "border_localization:=true")
    try:
        for msg_type, topic, qos in ((TransformStamped, "map_to_odom", LATCHED),
                                     (OccupancyGrid, "grid", LATCHED),
                                     (PoseArray, "goals", LATCHED), (Path, "path", RELIABLE)):
            probe.subscribe(msg_type, f"{ns}/planner/{topic}", qos=qos)
        start = probe.wait_for(f"{ns}/planner/map_to_odom", timeout_s=30.0)[-1]
        assert (start.header.frame_id, start.child_frame_id) == ("map", "odom")
        assert start.transform.translation.x == 0.0
        assert probe.wait_for(f"{ns}/planner/grid")[-1].header.frame_id == "map"
        odom_pub = probe.publisher(Odometry, f"{ns}/odom", 10)
        event_pub = probe.publisher(ContactEvent, f"{ns}/contact_events", RELIABLE)
        odom = Odometry()
        odom.header.frame_id = "odom"
        odom.pose.pose.position.x = -0.6
        odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = 1.0, 0.0  # yaw = pi
        _publish_for_a_second(probe, odom_pub, odom)
        probe.clear(f"{ns}/planner/map_to_odom")
        probe.clear(f"{ns}/planner/goals")
        event_pub.publish(_contact(probe, (-1.0, 0.0)))  # +x in the map: the border's normal
        moved = probe.wait_for(f"{ns}/planner/map_to_odom", timeout_s=10.0)[-1]
        assert moved.transform.translation.x == pytest.approx(-0.185, abs=1e-6)
        assert moved.transform.translation.y == 0.0
        goal = probe.wait_for(f"{ns}/planner/goals")[-1]
        assert goal.header.frame_id == "odom"
        assert goal.poses[0].position.x == pytest.approx(GOAL[0] + 0.185, abs=1e-6)
        odom.pose.pose.position.x = -0.3  # backed up, clear of the bump's ellipse
        deadline = time.monotonic() + 10.0
        path = None
        while time.monotonic() < deadline and path is None:
            odom.header.stamp = probe.node.get_clock().now().to_msg()
            odom_pub.publish(odom)
            time.sleep(0.1)
            path = next((p for p in probe.messages(f"{ns}/planner/path")
                         if p.poses and abs(p.poses[0].pose.position.x + 0.3) < 0.1), None)
        assert path is not None, "no path from the backed-up pose (-0.3, 0) m in odom"
        assert path.header.frame_id == "odom"
        end = path.poses[-1].pose.position
        assert math.hypot(end.x - GOAL[0] - 0.185, end.y - GOAL[1]) < 0.1
        # a wall facing the other way (normal -x in the map) is not the border
        probe.clear(f"{ns}/planner/map_to_odom")
        event_pub.publish(_contact(probe, (1.0, 0.0)))
        time.sleep(1.0)
        assert not probe.messages(f"{ns}/planner/map_to_odom")
        assert "bump on the border x_min" in planner.output()
    finally:
        planner.stop()


def test_a_repeated_bump_goes_in_grown(probe):
    """With `repeat_growth_m` the same contact twice: the second ellipse, in cells the grid
    already has, goes in with its footprint grown, and the sensed area gets larger."""
    ns = "/repeating"
    planner = _namespaced_planner(ns, "repeat_growth_m:=0.1")
    try:
        probe.subscribe(OccupancyGrid, f"{ns}/planner/grid", qos=LATCHED)
        probe.wait_for(f"{ns}/planner/grid", timeout_s=30.0)
        odom_pub = probe.publisher(Odometry, f"{ns}/odom", 10)
        event_pub = probe.publisher(ContactEvent, f"{ns}/contact_events", RELIABLE)
        odom = Odometry()
        odom.header.frame_id = "odom"
        odom.pose.pose.orientation.w = 1.0  # at the origin, facing +x
        _publish_for_a_second(probe, odom_pub, odom)
        sensed = []
        for _ in range(2):
            probe.clear(f"{ns}/planner/grid")
            event_pub.publish(_contact(probe, (-1.0, 0.0)))  # a wall ahead pushing back
            grid = _grid(probe.wait_for(f"{ns}/planner/grid", timeout_s=10.0)[-1])
            sensed.append(int(np.count_nonzero(grid == OCCUPANCY_SENSED)))
        # the grown ring: 0.1 m more footprint radius round a 0.52 m x 0.27 m ellipse
        assert sensed[0] > 0 and sensed[1] > 1.3 * sensed[0]
        assert "a repeat: footprint grown" in planner.output()
    finally:
        planner.stop()


class SideTouchStandIn:
    """For the side guard: a robot in `ns` that drives /cmd_vel's linear speed along +x but
    keeps its yaw (the streamline, re-sent from its pose toward (5, 2) m, stays ~0.4 rad to
    the left, so the navigator keeps turning left unless a guard holds it), and its left arm's
    compliance state at 50 Hz: the sensed force and the sphere's sideways speed set by
    `touch()`. Keeps (monotonic time [s], angular command [rad/s])."""

    SPHERE_M = (0.22, 0.19, 0.32)  # the left sphere's centre, base_link [m]

    def __init__(self, probe, ns: str):
        from ubot5_interfaces.msg import ComplianceState

        self.probe, self._state_type = probe, ComplianceState
        self.x_m, self.linear_m_s = 0.0, 0.0
        self.angular = []
        self.sensed_n, self.slide_m_s, self.sphere_y_m = (0.0, 0.0), 0.0, self.SPHERE_M[1]
        self.odom_pub = probe.publisher(Odometry, f"{ns}/odom", 10)
        self.path_pub = probe.publisher(Path, f"{ns}/planner/path", RELIABLE)
        self.state_pub = probe.publisher(ComplianceState, f"{ns}/left_arm/compliance_state",
                                         10)
        probe.node.create_subscription(Twist, f"{ns}/cmd_vel", self._on_cmd, RELIABLE)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _on_cmd(self, msg):
        self.linear_m_s = msg.linear.x
        self.angular.append((time.monotonic(), msg.angular.z))

    def touch(self, sensed_xy_n, slide_y_m_s):
        """From now: the sensed force (x, y) [N], base frame, and the sphere's y speed [m/s]."""
        self.sensed_n, self.slide_m_s = sensed_xy_n, slide_y_m_s

    def press(self, sensed_xy_n, slide_y_m_s, seconds, settle_s) -> float:
        """`touch()` for `seconds` [s], then no force and no slide for `settle_s` [s]; the
        monotonic time it began [s]."""
        self.touch(sensed_xy_n, slide_y_m_s)
        began = time.monotonic()
        time.sleep(seconds)
        self.touch((0.0, 0.0), 0.0)
        time.sleep(settle_s)
        return began

    def turn_rates(self, since_s, until_s):
        return [w for t, w in self.angular if since_s <= t < until_s]

    def _loop(self):
        dt, k = 0.02, 0
        while not self._stop.is_set():
            self.x_m += self.linear_m_s * dt
            self.sphere_y_m += self.slide_m_s * dt
            stamp = self.probe.node.get_clock().now().to_msg()
            odom = Odometry()
            odom.header.stamp, odom.header.frame_id = stamp, "odom"
            odom.pose.pose.position.x, odom.pose.pose.orientation.w = self.x_m, 1.0
            self.odom_pub.publish(odom)
            state = self._state_type(arm="left", mode="compliant", inputs_fresh=True)
            state.header.stamp, state.header.frame_id = stamp, "base_link"
            state.endpoint_position = Point(x=self.SPHERE_M[0], y=self.sphere_y_m,
                                            z=self.SPHERE_M[2])
            # the navigator reads the sensed force as minus the spring force
            state.spring_force_n.x, state.spring_force_n.y = (-self.sensed_n[0],
                                                              -self.sensed_n[1])
            self.state_pub.publish(state)
            if k % 10 == 0:
                path = Path()
                path.header.stamp, path.header.frame_id = stamp, "odom"
                for s in np.linspace(0.0, 1.0, 30):
                    pose = PoseStamped()
                    pose.pose.position.x = self.x_m + s * (5.0 - self.x_m)
                    pose.pose.position.y = s * 2.0
                    path.poses.append(pose)
                self.path_pub.publish(path)
            k += 1
            time.sleep(dt)

    def close(self):
        self._stop.set()
        self._thread.join(timeout=2.0)


def test_the_side_guard_holds_a_turn_for_a_side_push_not_for_a_slides_friction(probe):
    """The navigator node with `side_touch_force_n` 2.5 N and `side_touch_slide_window_s`
    0.5 s, turning left while exploring: the left sphere sliding outward at 0.04 m/s with a
    wall ahead's force and its friction (-2.6, -3.0) N leaves the turn alone; the same sphere
    held where it is and pressed inward (-0.5, -3.0) N holds it (drives straight on)."""
    ns = "/side_guard"
    navigator = NodeProcess(ROS2, "run", "ubot5_planner", "navigator_node", "--ros-args",
                            "-r", f"__ns:={ns}", "-p", "use_compliance:=false",
                            "-p", "side_touch_force_n:=2.5",
                            "-p", "side_touch_slide_window_s:=0.5", log_name="navigator_side")
    robot = SideTouchStandIn(probe, ns)
    goals_pub = probe.publisher(PoseArray, f"{ns}/planner/goals", LATCHED)
    try:
        goals = PoseArray()
        goals.header.frame_id = "odom"
        goals.poses.append(Pose(position=Point(x=5.0, y=2.0)))
        goals_pub.publish(goals)
        time.sleep(1.0)
        start = probe.call(Trigger, f"{ns}/navigator/start", Trigger.Request(),
                           timeout_s=30.0)
        assert start.success, start.message + navigator.output()[-2000:]
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline and not any(
                w > 0.1 for w in robot.turn_rates(time.monotonic() - 0.5, math.inf)):
            time.sleep(0.1)
        assert any(w > 0.1 for w in robot.turn_rates(0.0, math.inf)), \
            "not turning left: " + navigator.output()[-2000:]

        robot.touch((0.0, 0.0), 0.04)  # the sphere moving outward before it touches
        time.sleep(0.6)
        sliding = robot.press((-2.6, -3.0), 0.04, seconds=1.0, settle_s=1.0)
        rates = robot.turn_rates(sliding + 0.2, sliding + 2.0)
        assert rates and min(rates) > 0.1, (rates, navigator.output()[-2000:])

        pressed = robot.press((-0.5, -3.0), 0.0, seconds=1.0, settle_s=2.0)
        rates = robot.turn_rates(pressed + 0.5, pressed + 3.0)
        assert rates and max(abs(w) for w in rates) < 1e-6, (rates, navigator.output()[-2000:])
        assert navigator.alive()
    finally:
        robot.close()
        navigator.stop()
