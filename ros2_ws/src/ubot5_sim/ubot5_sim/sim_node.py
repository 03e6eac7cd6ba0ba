"""ROS 2 node around the simulator core: publishes sensors, takes commands, serves fixtures.

Topics (names relative, so namespaces and remapping work):
  joint_states      sensor_msgs/JointState  encoder position [rad] and velocity [rad/s]
  motor_currents    sensor_msgs/JointState  effort = measured motor current [A]
  odom              nav_msgs/Odometry       from the wheel encoders
  imu               sensor_msgs/Imu         chassis accelerometer [m/s^2] and gyroscope [rad/s]
                                            (no orientation: orientation_covariance[0] = -1)
  /clock            rosgraph_msgs/Clock     simulated time
  joint_position_commands  sensor_msgs/JointState (name, position [rad], optional velocity)
  joint_current_commands   sensor_msgs/JointState (name, effort = current reference [A])
  cmd_vel           geometry_msgs/Twist (modes stand and drive)
  /sim/truth/...    ground truth for scoring only; /sim/truth/base_pose (nav_msgs/Odometry):
                    base_link in the world frame, twist in base_link axes
"""

from __future__ import annotations

import functools
import threading
from array import array

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger
from ubot5_interfaces.srv import ApplyEndpointForce, RemoveObjects, SpawnBucket, SpawnWalls
from ubot5_node_support.log_throttle import KeyedThrottle
from ubot5_node_support.node_main import run_node
from ubot5_node_support.parameters import declare_described

from ubot5_sim.maze_file import load_maze_segments
from ubot5_sim.pacing import RealTimeFactorReport, RealTimePacer
from ubot5_sim.pybullet_world import WallSegment, WorldError
from ubot5_sim.simulator import SimCommandError, SimConfig, Ubot5Simulator

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def stamp_from_seconds(time_s: float) -> Time:
    """Message stamp for a simulated time [s], rounded to the nanosecond."""
    ns = round(time_s * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class SimNode(Node):
    def __init__(self):
        super().__init__("sim_node")
        p = self._declare_parameters()
        self.sim = Ubot5Simulator(SimConfig(
            physics_rate_hz=p["physics_rate_hz"], mode=p["mode"], seed=p["seed"],
            current_command_timeout_s=p["current_command_timeout_s"],
            cmd_vel_timeout_s=p["cmd_vel_timeout_s"],
            end_effector_contact_stiffness_n_per_m=(
                p["end_effector_contact_stiffness_n_per_m"] or None),
            end_effector_contact_damping_n_s_per_m=(
                p["end_effector_contact_damping_n_s_per_m"] or None)))
        self._params = p
        self._steps_per_publish = max(1, round(p["physics_rate_hz"] / p["publish_rate_hz"]))
        self._publishes_per_truth = max(1, round(p["publish_rate_hz"] / p["truth_rate_hz"]))
        self._lock = threading.Lock()
        self._throttle = KeyedThrottle(interval_s=2.0)
        self._running = True
        # Lockstep (tests on a loaded machine): the newest current command's stamp [ns].
        self._command_stamp_ns = -1
        self._command_arrived = threading.Condition()
        self._names = list(self.sim.joint_names)

        self._joint_state_msg = self._joint_msg(Time())
        self._current_msg = self._joint_msg(Time())
        self._clock_msg = Clock()
        self._odom_msg_buffer = Odometry()
        self._odom_msg_buffer.header.frame_id = p["odom_frame_id"]
        self._odom_msg_buffer.child_frame_id = p["base_frame_id"]
        self._joint_pub = self.create_publisher(JointState, "joint_states", qos_profile_sensor_data)
        self._current_pub = self.create_publisher(JointState, "motor_currents",
                                                  qos_profile_sensor_data)
        self._odom_pub = self.create_publisher(Odometry, "odom", qos_profile_sensor_data)
        self._imu_msg = Imu()
        self._imu_msg.header.frame_id = p["imu_frame_id"]
        self._imu_msg.orientation_covariance[0] = -1.0
        self._imu_pub = self.create_publisher(Imu, "imu", qos_profile_sensor_data)
        self._clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self._truth_current_pub = self.create_publisher(JointState, "/sim/truth/motor_currents", 10)
        self._truth_force_pubs = {
            arm: self.create_publisher(WrenchStamped, f"/sim/truth/{arm}_arm/applied_force", 10)
            for arm in ("left", "right")}
        self._truth_pose_pub = self.create_publisher(Odometry, "/sim/truth/base_pose", 10)
        self._truth_bucket_pub = self.create_publisher(PoseStamped, "/sim/truth/bucket_pose", 10)

        self.create_subscription(JointState, "joint_position_commands", self._on_position_command,
                                 COMMAND_QOS)
        self.create_subscription(JointState, "joint_current_commands", self._on_current_command,
                                 COMMAND_QOS)
        if p["mode"] != "balance":  # balancing, cmd_vel is the balance controller's input
            self.create_subscription(Twist, "cmd_vel", self._on_cmd_vel, COMMAND_QOS)
        self.create_service(ApplyEndpointForce, "/sim/apply_endpoint_force", self._on_apply_force)
        self.create_service(SpawnWalls, "/sim/spawn_walls", self._on_spawn_walls)
        self.create_service(SpawnBucket, "/sim/spawn_bucket", self._on_spawn_bucket)
        self.create_service(RemoveObjects, "/sim/remove_objects", self._on_remove_objects)
        self.create_service(Trigger, "/sim/reset", self._on_reset)

        self._thread = threading.Thread(target=self._run, name="physics", daemon=True)
        self._thread.start()
        self.get_logger().info(
            f"uBot-5 simulator up: mode {p['mode']}, seed {p['seed']}, physics "
            f"{p['physics_rate_hz']:.0f} Hz, publishing {p['publish_rate_hz']:.0f} Hz, "
            f"real-time factor {p['real_time_factor']:g}; {len(self._names)} joints; "
            "end-effector contacts " + ", ".join(
                f"{arm} {c.stiffness_n_per_m:.3g} N/m {c.damping_n_s_per_m:.3g} N s/m"
                for arm, c in self.sim.end_effector_contact.items()))

    def _declare_parameters(self) -> dict:
        declare = functools.partial(declare_described, self)

        p = {
            "mode": declare("mode", "stand",
                            "stand: base held fixed (thesis grasp set-up); drive: free on its "
                            "wheels and casters, cmd_vel drives the wheels; balance: on its two "
                            "wheels, which take current commands (balance controller)"),
            "seed": declare("seed", 0, "seed of this robot's hardware errors"),
            "physics_rate_hz": declare("physics_rate_hz", 2000.0,
                                       "physics and servo rate [Hz]", 1000.0, 20000.0),
            "publish_rate_hz": declare("publish_rate_hz", 500.0,
                                       "sensor publication rate [Hz]", 1.0, 20000.0),
            "truth_rate_hz": declare("truth_rate_hz", 100.0, "ground-truth topic rate [Hz]",
                                     1.0, 20000.0),
            "real_time_factor": declare("real_time_factor", 1.0,
                                        "simulated/wall time; 0 = as fast as possible", 0.0,
                                        1000.0),
            "current_command_timeout_s": declare(
                "current_command_timeout_s", 0.1,
                "joints in current mode hold position when commands stop this long [s]",
                0.001, 10.0),
            "cmd_vel_timeout_s": declare("cmd_vel_timeout_s", 0.5,
                                         "wheels stop when cmd_vel stops this long [s]",
                                         0.01, 10.0),
            "rtf_report_period_s": declare(
                "rtf_report_period_s", 10.0,
                "log the achieved real-time factor this often (wall time) [s]; 0 = never",
                0.0, 3600.0),
            "base_frame_id": declare("base_frame_id", "base_link", "robot base frame (REP 105)"),
            "odom_frame_id": declare("odom_frame_id", "odom", "odometry frame (REP 105)"),
            "imu_frame_id": declare("imu_frame_id", "imu_link", "frame of the imu readings"),
            "world_frame_id": declare("world_frame_id", "world", "ground-truth world frame"),
            "wall_thickness_m": declare("wall_thickness_m", 0.05, "default wall thickness [m]",
                                        0.001, 1.0),
            "wall_height_m": declare("wall_height_m", 0.8, "default wall height [m]", 0.01, 3.0),
            "end_effector_contact_stiffness_n_per_m": declare(
                "end_effector_contact_stiffness_n_per_m", 0.0,
                "contact spring of the rubber end-effectors [N/m]; 0: this robot's rubber "
                "balls (Hertz contact matched to a linear spring, drawn from the seed)",
                0.0, 1.0e7),
            "end_effector_contact_damping_n_s_per_m": declare(
                "end_effector_contact_damping_n_s_per_m", 0.0,
                "contact damper of the rubber end-effectors [N s/m]; 0: from the rubber's "
                "coefficient of restitution at the contact spring in effect", 0.0, 1.0e5),
            "lockstep_timeout_s": declare(
                "lockstep_timeout_s", 0.0,
                "0: free-running. > 0: after each sensor publication wait up to this long "
                "(wall time) for a joint_current_commands message stamped with that sample "
                "before stepping on, as if the controller were never late (for tests of a "
                "current-controlled loop on a loaded machine) [s]", 0.0, 10.0),
        }
        if p["publish_rate_hz"] > p["physics_rate_hz"]:
            raise ValueError("publish_rate_hz must not exceed physics_rate_hz")
        return p

    # Physics thread -------------------------------------------------------------------------
    def _run(self) -> None:
        pacer = RealTimePacer(self._params["real_time_factor"])
        report = RealTimeFactorReport(self._params["rtf_report_period_s"])
        publishes = 0
        while self._running and self.context.ok():
            with self._lock:
                self.sim.step(self._steps_per_publish)
                try:
                    self._publish_sensors()
                    if publishes % self._publishes_per_truth == 0:
                        self._publish_truth()
                except RCLError:
                    if not self.context.ok():
                        return  # shutting down (Ctrl-C) while publishing
                    raise
                timeouts, self.sim.timeouts = self.sim.timeouts, []
                now_s = self.sim.time_s
            for text in timeouts:
                self._warn(text)
            publishes += 1
            if self._params["lockstep_timeout_s"] > 0:
                self._wait_for_command(round(now_s * 1e9))
            pacer.wait(now_s)
            text = report.update(now_s)
            if text:
                self.get_logger().info(text)

    def _wait_for_command(self, stamp_ns: int) -> None:
        with self._command_arrived:
            self._command_arrived.wait_for(lambda: self._command_stamp_ns >= stamp_ns
                                           or not self._running,
                                           timeout=self._params["lockstep_timeout_s"])

    def _joint_msg(self, stamp: Time, position=None, velocity=None, effort=None,
                   msg: JointState | None = None) -> JointState:
        """Fills `msg` (reused at high rates: names are set once) or a new JointState."""
        if msg is None:
            msg = JointState(name=self._names)
            msg.header.frame_id = self._params["base_frame_id"]
        msg.header.stamp = stamp
        # array.array is the message setters' fast path (no per-element type checks).
        if position is not None:
            msg.position = array("d", position.tobytes())
        if velocity is not None:
            msg.velocity = array("d", velocity.tobytes())
        if effort is not None:
            msg.effort = array("d", effort.tobytes())
        return msg

    def _publish_sensors(self) -> None:
        stamp = stamp_from_seconds(self.sim.time_s)
        q, qd = self.sim.joint_state()
        self._joint_pub.publish(self._joint_msg(stamp, q, qd, msg=self._joint_state_msg))
        self._current_pub.publish(self._joint_msg(stamp, effort=self.sim.measured_currents_a(),
                                                  msg=self._current_msg))
        self._odom_pub.publish(self._odom_msg(stamp))
        self._imu_pub.publish(self._imu_reading_msg(stamp))
        self._clock_msg.clock = stamp
        self._clock_pub.publish(self._clock_msg)

    def _imu_reading_msg(self, stamp: Time) -> Imu:
        reading = self.sim.imu_reading()
        msg = self._imu_msg
        msg.header.stamp = stamp
        a, w = msg.linear_acceleration, msg.angular_velocity
        a.x, a.y, a.z = reading.linear_acceleration_m_s2.tolist()
        w.x, w.y, w.z = reading.angular_velocity_rad_s.tolist()
        return msg

    def _odom_msg(self, stamp: Time) -> Odometry:
        odom = self.sim.odometry
        msg = self._odom_msg_buffer
        msg.header.stamp = stamp
        msg.pose.pose.position.x = odom.pose.x_m
        msg.pose.pose.position.y = odom.pose.y_m
        msg.pose.pose.orientation.z = float(np.sin(odom.pose.yaw_rad / 2))
        msg.pose.pose.orientation.w = float(np.cos(odom.pose.yaw_rad / 2))
        msg.twist.twist.linear.x = odom.linear_velocity_m_s
        msg.twist.twist.angular.z = odom.angular_velocity_rad_s
        return msg

    def _publish_truth(self) -> None:
        stamp = stamp_from_seconds(self.sim.time_s)
        self._truth_current_pub.publish(self._joint_msg(stamp, effort=self.sim.true_current_a))
        world_from_base = self.sim.world.rotation_world_from_base()
        for arm, force_world in self.sim.applied_endpoint_forces_world_n().items():
            msg = WrenchStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = self._params["base_frame_id"]
            fx, fy, fz = (world_from_base.T @ force_world).tolist()
            msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = fx, fy, fz
            self._truth_force_pubs[arm].publish(msg)
        position, orientation = self.sim.world.base_pose()
        pose = Odometry()
        pose.header.stamp = stamp
        pose.header.frame_id = self._params["world_frame_id"]
        pose.child_frame_id = self._params["base_frame_id"]
        (pose.pose.pose.position.x, pose.pose.pose.position.y,
         pose.pose.pose.position.z) = position.tolist()
        (pose.pose.pose.orientation.x, pose.pose.pose.orientation.y,
         pose.pose.pose.orientation.z, pose.pose.pose.orientation.w) = orientation.tolist()
        linear_world, angular_world = self.sim.world.base_velocity()
        (pose.twist.twist.linear.x, pose.twist.twist.linear.y,
         pose.twist.twist.linear.z) = (world_from_base.T @ linear_world).tolist()
        (pose.twist.twist.angular.x, pose.twist.twist.angular.y,
         pose.twist.twist.angular.z) = (world_from_base.T @ angular_world).tolist()
        self._truth_pose_pub.publish(pose)
        self._publish_bucket_truth(stamp)

    def _publish_bucket_truth(self, stamp: Time) -> None:
        """The newest bucket's centre-of-mass pose in the world frame (while there is one)."""
        bucket = self.sim.bucket_pose()
        if bucket is None:
            return
        _, position, orientation = bucket
        msg = PoseStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = self._params["world_frame_id"]
        (msg.pose.position.x, msg.pose.position.y, msg.pose.position.z) = position.tolist()
        (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
         msg.pose.orientation.w) = orientation.tolist()
        self._truth_bucket_pub.publish(msg)

    # Commands -------------------------------------------------------------------------------
    def _warn(self, text: str) -> None:
        admitted = self._throttle.admit(text)
        if admitted is not None:
            self.get_logger().warning(admitted)

    def _command(self, apply, *args) -> None:
        try:
            with self._lock:
                warnings = apply(*args)
        except SimCommandError as exc:
            self._warn(f"command rejected: {exc}")
            return
        for text in warnings:
            self._warn(text)

    def _on_position_command(self, msg: JointState) -> None:
        velocity = msg.velocity if len(msg.velocity) else None
        self._command(self.sim.command_positions, msg.name, msg.position, velocity)

    def _on_current_command(self, msg: JointState) -> None:
        self._command(self.sim.command_currents, msg.name, msg.effort)
        if self._params["lockstep_timeout_s"] > 0:
            with self._command_arrived:
                stamp = msg.header.stamp
                self._command_stamp_ns = max(self._command_stamp_ns,
                                             stamp.sec * 1_000_000_000 + stamp.nanosec)
                self._command_arrived.notify_all()

    def _on_cmd_vel(self, msg: Twist) -> None:
        self._command(self.sim.command_base_velocity, msg.linear.x, msg.angular.z)

    # Fixture services -----------------------------------------------------------------------
    def _respond(self, response, action, success_message):
        try:
            with self._lock:
                result = action()
        except (SimCommandError, WorldError, OSError, ValueError) as exc:
            response.success = False
            response.message = str(exc)
            self._warn(f"fixture request failed: {exc}")
            return response, None
        response.success = True
        response.message = success_message(result) if callable(success_message) else success_message
        return response, result

    def _on_apply_force(self, request, response):
        force = (request.force_n.x, request.force_n.y, request.force_n.z)
        if request.enable:
            def action():
                return self.sim.apply_endpoint_force(request.arm, force,
                                                     request.frame_id or "base_link",
                                                     request.duration_s)
            duration = (f"for {request.duration_s:g} s" if request.duration_s > 0
                        else "until cleared")
            text = (f"applying ({force[0]:g}, {force[1]:g}, {force[2]:g}) N at the "
                    f"{request.arm} end-effector {duration}")
        else:
            def action():
                return self.sim.clear_endpoint_force(request.arm)
            text = f"force on the {request.arm} end-effector cleared"
        return self._respond(response, action, text)[0]

    def _on_spawn_walls(self, request, response):
        def action():
            if request.maze_file:
                segments = load_maze_segments(request.maze_file)
            else:
                lengths = {len(request.x0), len(request.y0), len(request.x1), len(request.y1)}
                if len(lengths) != 1:
                    raise SimCommandError("x0, y0, x1, y1 must have equal lengths")
                segments = [WallSegment(*s) for s in zip(request.x0, request.y0, request.x1,
                                                         request.y1)]
            if not segments:
                raise SimCommandError("no wall segments given")
            return self.sim.spawn_walls(segments,
                                        request.thickness_m or self._params["wall_thickness_m"],
                                        request.height_m or self._params["wall_height_m"])
        response, names = self._respond(response, action, lambda n: f"spawned {len(n)} walls")
        response.names = names or []
        return response

    def _on_spawn_bucket(self, request, response):
        def action():
            defaults = {"diameter_m": 0.2032, "height_m": 0.25, "mass_kg": 1.88,
                        "lateral_friction": 0.8}
            kwargs = {k: getattr(request, k) or v for k, v in defaults.items()}
            position = request.position_m
            if position.x == position.y == position.z == 0.0:
                return self.sim.spawn_bucket(**kwargs)
            return self.sim.spawn_bucket(**kwargs, position_m=(position.x, position.y, position.z))
        response, name = self._respond(response, action, lambda n: f"spawned {n}")
        response.name = name or ""
        return response

    def _on_remove_objects(self, request, response):
        response, removed = self._respond(response, lambda: self.sim.remove_objects(request.names),
                                          lambda n: f"removed {n} objects")
        response.removed = removed or 0
        return response

    def _on_reset(self, request, response):
        return self._respond(response, self.sim.reset, "simulator reset")[0]

    def shutdown(self) -> None:
        self._running = False
        with self._command_arrived:
            self._command_arrived.notify_all()
        self._thread.join(timeout=2.0)
        self.sim.close()


def main(args=None) -> None:
    # One executor thread: a multi-threaded one costs the physics thread ~20 % in GIL
    # contention, and the callbacks only queue commands under the lock.
    run_node("sim_node", SimNode,
             startup_errors=(ValueError, InvalidParameterValueException, OSError),
             on_shutdown=lambda node: node.shutdown(), args=args)


if __name__ == "__main__":
    main()
