"""Node: compliant end-effectors and endpoint position control of both arms (issue 5).

Thin ROS layer over `arm_compliance.ArmComplianceController` (one per arm). Runs one control
cycle per joint_states sample (the simulator / robot publishes them at 500 Hz); a timer
watchdog holds an arm when the samples stop.

Subscribes  joint_states, motor_currents (sensor_msgs/JointState, sensor QoS),
            imu (sensor_msgs/Imu, sensor QoS: with `gravity_from_tilt` the arms' gravity
            torques follow the base's tilt, as the force estimator's do),
            {arm}/equilibrium_target, {arm}/endpoint_target (geometry_msgs/PointStamped,
            base frame)
Publishes   {arm}/compliance_state (ubot5_interfaces/ComplianceState, every cycle),
            joint_current_requests (JointState effort [A]: the motor interface's gateway
            clips them to the thermal allowance), joint_position_commands (holds and endpoint
            references), contact_events (ubot5_interfaces/ContactEvent, source "deflection")
Services    {arm}/set_control_mode (ubot5_interfaces/SetControlMode), rearm_contacts
            (std_srvs/Trigger: each compliant arm's deflection contacts are measured from
            where it rests now, until it relaxes below `deflection_contact_off_m`; the
            navigator calls it when it drives on after a bump)
Actions     {arm}/apply_force_profile (ubot5_interfaces/action/ApplyForceProfile)
{arm} = left_arm / right_arm.

The subscriptions belong to a hidden companion node, `_compliance_controller_node_companion`,
spun in a thread of its own (ubot5_node_support.companion_node): the control cycle runs there.
The services, the actions and the watchdog stay on this node's multi-threaded executor.
"""

from __future__ import annotations

import functools
import math
import re
import threading
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PointStamped, Vector3
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger
from ubot5_description.joint_torque_gains import GainsFileError, load_configured_gains
from ubot5_force.contact_detector import ContactDetector, ContactDetectorError
from ubot5_force.imu_gravity_input import ImuGravityInput, declare_imu_gravity_parameters
from ubot5_force.sliding_contact_parameters import declare_sliding_parameters, sliding_config
from ubot5_force.tilt_estimator import TiltEstimatorError
from ubot5_interfaces.action import ApplyForceProfile
from ubot5_interfaces.msg import ComplianceState, ContactEvent
from ubot5_interfaces.srv import SetControlMode
from ubot5_node_support.companion_node import CompanionNode
from ubot5_node_support.log_throttle import KeyedThrottle
from ubot5_node_support.node_main import run_node
from ubot5_node_support.parameters import ParameterRangeError, declare_described

from ubot5_driver.arm_compliance import (
    MODES,
    ArmCommand,
    ArmComplianceController,
    ComplianceConfig,
    ComplianceError,
)
from ubot5_driver.endpoint_controller import EndpointTargetError
from ubot5_driver.virtual_spring import SpringGains

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
# Sensor data, newest sample only: a cycle that runs late works on the latest state, not on a
# queue of old ones (latency destabilises the springs).
LATEST_SENSOR_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
EVENT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
POLL_S = 0.02
PAIR_TOLERANCE_S = 0.005  # joint states and currents this far apart still make a pair [s]
SENSOR_STALL_S = 5.0  # a force profile aborts when the sensor time stands still this long
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?")


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _stamp(t_s: float) -> Time:
    ns = round(t_s * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _point(v) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _vector(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


class _Arm:
    def __init__(self, name: str, controller: ArmComplianceController):
        self.name = name  # "left" / "right"
        self.ns = f"{name}_arm"
        self.controller = controller
        self.state_pub = None
        self.last: ArmCommand | None = None
        self.last_position_command: np.ndarray | None = None
        self.last_mode: str | None = None
        self.last_position_wall_s = -math.inf
        self.last_currents: np.ndarray | None = None
        self.profile_busy = False


class ComplianceControllerNode(Node):
    def __init__(self):
        super().__init__("compliance_controller_node")
        self._throttle = KeyedThrottle(2.0)
        self._lock = threading.Lock()
        p = self._declare_parameters()
        self._p = p
        gains = self._load_gains(p["calibration_file"])
        config = self._config(p)
        self._arms: dict[str, _Arm] = {
            arm: _Arm(arm, ArmComplianceController(arm, config, gains)) for arm in p["arms"]}
        # Deflection contacts: the detector's "force" is the horizontal deflection [m]
        # (thresholds in metres); the events carry the spring force.
        self._contacts = ContactDetector(p["deflection_contact_on_m"],
                                         p["deflection_contact_off_m"],
                                         p["contact_min_interval_s"],
                                         p["end_effector_radius_m"], arms=tuple(p["arms"]),
                                         sliding=sliding_config(p))
        self._contacts_lock = threading.Lock()  # the control cycle and rearm_contacts
        self._input_lock = threading.Lock()
        self._latest_js: JointState | None = None
        self._latest_mc: JointState | None = None
        self._js_stamp_s: float | None = None
        self._js_wall_s = -math.inf
        self._last_q: dict[str, tuple] = {}
        self._index_cache: dict[tuple, np.ndarray | None] = {}
        self._current_pub = self.create_publisher(JointState, "joint_current_requests",
                                                  COMMAND_QOS)
        self._position_pub = self.create_publisher(JointState, "joint_position_commands",
                                                   COMMAND_QOS)
        self._event_pub = self.create_publisher(ContactEvent, "contact_events", EVENT_QOS)
        # The sensor input, the control cycle it runs and the targets, in a thread of their
        # own: the force-profile action blocks while it follows them.
        self._companion = CompanionNode(self)
        self._requests = ReentrantCallbackGroup()
        self._companion.subscribe(JointState, "joint_states", self._on_joint_states,
                                  LATEST_SENSOR_QOS)
        self._companion.subscribe(JointState, "motor_currents", self._on_motor_currents,
                                  LATEST_SENSOR_QOS)
        self._imu = ImuGravityInput(p)
        if self._imu.gravity_from_tilt:
            self._companion.subscribe(Imu, "imu", self._on_imu, qos_profile_sensor_data)
        for arm in self._arms.values():
            arm.state_pub = self.create_publisher(ComplianceState, f"{arm.ns}/compliance_state",
                                                  10)
            self._companion.subscribe(
                PointStamped, f"{arm.ns}/equilibrium_target",
                lambda msg, a=arm: self._on_target(a, msg, "equilibrium"), COMMAND_QOS)
            self._companion.subscribe(
                PointStamped, f"{arm.ns}/endpoint_target",
                lambda msg, a=arm: self._on_target(a, msg, "endpoint"), COMMAND_QOS)
            self.create_service(SetControlMode, f"{arm.ns}/set_control_mode",
                                lambda req, res, a=arm: self._on_set_mode(a, req, res),
                                callback_group=self._requests)
            ActionServer(self, ApplyForceProfile, f"{arm.ns}/apply_force_profile",
                         execute_callback=lambda goal, a=arm: self._execute_profile(a, goal),
                         goal_callback=lambda goal, a=arm: self._on_profile_goal(a, goal),
                         cancel_callback=lambda _goal: CancelResponse.ACCEPT,
                         callback_group=self._requests)
        self.create_service(Trigger, "rearm_contacts", self._on_rearm_contacts,
                            callback_group=self._requests)
        self.create_timer(p["watchdog_period_s"], self._on_watchdog,
                          callback_group=MutuallyExclusiveCallbackGroup())
        self._companion.start()
        self.get_logger().info(
            f"compliance controller up (arms {', '.join(self._arms)}; gravity "
            f"{config.gravity_source}; radial {config.springs.radial_stiffness_n_per_m:g} N/m, "
            f"vertical {config.springs.vertical_stiffness_up_n_per_m:g} / "
            f"{config.springs.vertical_stiffness_down_n_per_m:g} N/m; gains from "
            f"{self._gains_source})")

    def destroy_node(self):
        self._companion.stop()
        return super().destroy_node()

    # Parameters ------------------------------------------------------------------------------
    def _declare_parameters(self) -> dict:
        d = functools.partial(declare_described, self)
        p = {
            "arms": list(d("arms", ["left", "right"], "arms served: left and/or right")),
            "base_frame": d("base_frame", "base_link",
                            "frame of targets and published vectors (targets in another "
                            "frame are rejected)"),
            "calibration_file": d("calibration_file", "",
                                  "joint torque gains YAML (gain_calibration); empty = the "
                                  "package's config/joint_torque_gains.yaml"),
            "gravity_source": d("gravity_source", "model",
                                "gravity torques: 'model' (Pinocchio at the present posture) "
                                "or 'sensed' (held at the torques sensed on switching, thesis)"),
            "radial_stiffness_n_per_m": d("radial_stiffness_n_per_m", 250.0,
                                          "horizontal radial spring [N/m]", 0.0, 5000.0),
            "vertical_stiffness_up_n_per_m": d("vertical_stiffness_up_n_per_m", 250.0,
                                               "vertical spring above the equilibrium [N/m]",
                                               0.0, 5000.0),
            "vertical_stiffness_down_n_per_m": d("vertical_stiffness_down_n_per_m", 800.0,
                                                 "vertical spring below the equilibrium "
                                                 "[N/m]", 0.0, 5000.0),
            "horizontal_damping_n_s_per_m": d("horizontal_damping_n_s_per_m", 25.0,
                                              "horizontal end-effector damping [N s/m]",
                                              0.0, 500.0),
            "vertical_damping_n_s_per_m": d("vertical_damping_n_s_per_m", 25.0,
                                            "vertical end-effector damping [N s/m]",
                                            0.0, 500.0),
            "max_force_n": d("max_force_n", 25.0, "cap on the spring force [N]", 0.1, 100.0),
            "equilibrium_speed_m_s": d("equilibrium_speed_m_s", 0.10,
                                       "speed of the equilibrium toward its target [m/s]",
                                       1e-4, 10.0),
            "endpoint_speed_m_s": d("endpoint_speed_m_s", 0.10,
                                    "endpoint mode: end-effector speed [m/s]", 1e-4, 2.0),
            "endpoint_time_constant_s": d("endpoint_time_constant_s", 0.10,
                                          "endpoint mode: approach time constant near the "
                                          "target [s]", 0.002, 10.0),
            "null_space_gain_per_s": d("null_space_gain_per_s", 2.0,
                                       "endpoint mode: null-space pull to the posture [1/s]",
                                       0.0, 100.0),
            "target_tolerance_m": d("target_tolerance_m", 0.005,
                                    "target reached within this distance [m]", 1e-4, 0.5),
            "blend_s": d("blend_s", 0.10, "mode switch: current blend time [s]", 0.0, 5.0),
            "watchdog_timeout_s": d("watchdog_timeout_s", 0.05,
                                    "inputs older than this hold the arm [s]", 0.005, 5.0),
            "age_reference": d("age_reference", "receipt",
                               "watchdog age of the inputs: 'receipt' (wall time since they "
                               "arrived) or 'clock' (node clock - stamp; use_sim_time with the "
                               "simulator)"),
            "watchdog_period_s": d("watchdog_period_s", 0.01,
                                   "how often the watchdog checks the inputs' age [s]",
                                   0.001, 1.0),
            "current_limit_fraction": d("current_limit_fraction", 1.0,
                                        "current limit as a fraction of the continuous rating "
                                        "(and never above the thermal allowance)", 0.01, 2.0),
            "hold_stiffness_a_per_rad": list(d(
                "hold_stiffness_a_per_rad", [120.0, 150.0, 80.0, 120.0],
                "the servo's position gains (tilt, pan, twist, elbow) [A/rad]")),
            "friction_compensation_fraction": d(
                "friction_compensation_fraction", 0.9,
                "at rest: this fraction of the calibrated static friction, in the spring "
                "torque's direction", 0.0, 1.5),
            "coulomb_compensation_fraction": d(
                "coulomb_compensation_fraction", 0.6,
                "moving: this fraction of the calibrated static friction, in the motion's "
                "direction", 0.0, 1.5),
            "yield_bias_n": d(
                "yield_bias_n", 0.0,
                "at rest the friction compensation leans as if the spring pushed this much "
                "along yield_direction [N] (a bumper: walls ahead meet compensated joints); "
                "0 = off", 0.0, 20.0),
            "yield_direction": list(d(
                "yield_direction", [-1.0, 0.0, 0.0],
                "unit vector (base frame) along which the end-effector should give way")),
            "null_space_stiffness_nm_per_rad": d(
                "null_space_stiffness_nm_per_rad", 0.0,
                "compliant mode: joint spring toward the posture, in the Jacobian's null space "
                "only (keeps the elbow from drifting while the equilibrium moves) [N m/rad]; "
                "0 = off", 0.0, 50.0),
            "deflection_contact_on_m": d("deflection_contact_on_m", 0.02,
                                         "compliant arm: horizontal deflection that signals "
                                         "a contact [m] (thesis 6: 2 cm)", 0.001, 0.5),
            "deflection_contact_off_m": d("deflection_contact_off_m", 0.01,
                                          "deflection below which the contact ends [m]",
                                          0.0, 0.5),
            "contact_min_interval_s": d("contact_min_interval_s", 0.5,
                                        "at most one contact event per arm this often [s]",
                                        0.0, 60.0),
            "end_effector_radius_m": d("end_effector_radius_m", 0.04,
                                       "end-effector sphere radius [m]", 0.0, 0.5),
            **declare_sliding_parameters(d),
            "position_refresh_s": d("position_refresh_s", 0.5,
                                    "hold: resend an unchanged position hold this often [s]",
                                    0.01, 60.0),
        }
        known = ("left", "right")
        if not p["arms"] or any(a not in known for a in p["arms"]) or len(set(p["arms"])) != len(
                p["arms"]):
            raise ParameterRangeError(f"arms must be distinct values of {known}, got "
                                      f"{p['arms']}")
        if p["deflection_contact_off_m"] > p["deflection_contact_on_m"]:
            raise ParameterRangeError("deflection_contact_off_m must be <= "
                                      "deflection_contact_on_m")
        if p["age_reference"] not in ("receipt", "clock"):
            raise ParameterRangeError(f"age_reference must be 'receipt' or 'clock', got "
                                      f"'{p['age_reference']}'")
        if len(p["hold_stiffness_a_per_rad"]) != 4:
            raise ParameterRangeError("hold_stiffness_a_per_rad needs 4 values")
        p.update(declare_imu_gravity_parameters(d))
        return p

    def _config(self, p: dict) -> ComplianceConfig:
        try:
            springs = SpringGains(
                radial_stiffness_n_per_m=p["radial_stiffness_n_per_m"],
                vertical_stiffness_up_n_per_m=p["vertical_stiffness_up_n_per_m"],
                vertical_stiffness_down_n_per_m=p["vertical_stiffness_down_n_per_m"],
                horizontal_damping_n_s_per_m=p["horizontal_damping_n_s_per_m"],
                vertical_damping_n_s_per_m=p["vertical_damping_n_s_per_m"],
                max_force_n=p["max_force_n"])
            return ComplianceConfig(
                springs=springs, gravity_source=p["gravity_source"],
                equilibrium_speed_m_s=p["equilibrium_speed_m_s"],
                endpoint_speed_m_s=p["endpoint_speed_m_s"],
                endpoint_time_constant_s=p["endpoint_time_constant_s"],
                null_space_gain_per_s=p["null_space_gain_per_s"],
                target_tolerance_m=p["target_tolerance_m"], blend_s=p["blend_s"],
                watchdog_timeout_s=p["watchdog_timeout_s"],
                current_limit_fraction=p["current_limit_fraction"],
                hold_stiffness_a_per_rad=tuple(p["hold_stiffness_a_per_rad"]),
                friction_compensation_fraction=p["friction_compensation_fraction"],
                coulomb_compensation_fraction=p["coulomb_compensation_fraction"],
                end_effector_radius_m=p["end_effector_radius_m"],
                yield_bias_n=p["yield_bias_n"],
                yield_direction_base=tuple(p["yield_direction"]),
                null_space_stiffness_nm_per_rad=p["null_space_stiffness_nm_per_rad"])
        except ValueError as exc:
            raise ParameterRangeError(str(exc)) from exc

    def _load_gains(self, path_text: str):
        configured = load_configured_gains(path_text)
        if configured.warning:
            self.get_logger().warning(configured.warning)
        self._gains_source = configured.source
        return configured.gains

    def _warn(self, text: str) -> None:
        """Log `text`, throttled per message with its numbers masked (one key per kind)."""
        admitted = self._throttle.admit(_NUMBER.sub("#", text), text)
        if admitted is not None:
            self.get_logger().warning(admitted)

    # Inputs ----------------------------------------------------------------------------------
    def _indices(self, names: tuple, joints: tuple) -> np.ndarray | None:
        key = (names, joints)
        if key not in self._index_cache:
            lookup = {n: i for i, n in enumerate(names)}
            idx = (np.array([lookup[j] for j in joints], dtype=int)
                   if all(j in lookup for j in joints) else None)
            if len(self._index_cache) > 50:
                self._index_cache.clear()
            self._index_cache[key] = idx
        return self._index_cache[key]

    def _on_motor_currents(self, msg: JointState) -> None:
        if len(msg.effort) != len(msg.name):
            self._warn(f"motor_currents: {len(msg.name)} names but {len(msg.effort)} efforts: "
                       "ignored")
            return
        with self._input_lock:
            self._latest_mc = msg
        self._try_pair()

    def _on_joint_states(self, msg: JointState) -> None:
        if len(msg.position) != len(msg.name) or len(msg.velocity) != len(msg.name):
            self._warn(f"joint_states: {len(msg.name)} names but {len(msg.position)} positions "
                       f"/ {len(msg.velocity)} velocities: ignored")
            return
        with self._input_lock:
            self._latest_js = msg
        self._try_pair()

    def _on_imu(self, msg: Imu) -> None:
        with self._input_lock:
            joints = self._latest_js
        try:
            update = self._imu.update(msg, joints)
        except TiltEstimatorError as exc:
            self._warn(f"imu sample rejected (gravity kept as it was): {exc}")
            return
        if update is None or update.gravity_base_m_s2 is None:
            return
        with self._lock:
            for arm in self._arms.values():
                arm.controller.set_gravity_base(update.gravity_base_m_s2)

    def _try_pair(self) -> None:
        """Run a control cycle on each new joint_states sample with motor currents at most
        PAIR_TOLERANCE_S apart (the same sample, or its neighbour when one was dropped)."""
        with self._input_lock:
            js, mc = self._latest_js, self._latest_mc
            if js is None or mc is None:
                return
            t_s = _stamp_s(js.header.stamp)
            if (abs(t_s - _stamp_s(mc.header.stamp)) > PAIR_TOLERANCE_S
                    or t_s == self._js_stamp_s):
                return
            if self._js_stamp_s is not None and t_s < self._js_stamp_s - 1.0:
                self.get_logger().info("sensor time went backwards (simulator reset?)")
            self._js_stamp_s = t_s
            self._js_wall_s = time.monotonic()
        names, cur_names = tuple(js.name), tuple(mc.name)
        positions = np.asarray(js.position, dtype=float)
        velocities = np.asarray(js.velocity, dtype=float)
        efforts = np.asarray(mc.effort, dtype=float)
        currents_by_arm = {}
        for arm in self._arms.values():
            joints = arm.controller.joint_names
            qi, ci = self._indices(names, joints), self._indices(cur_names, joints)
            if qi is None or ci is None:
                self._warn(f"joint_states / motor_currents lack joints of the {arm.name} arm "
                           f"{list(joints)}")
                continue
            q, qd, currents = positions[qi], velocities[qi], efforts[ci]
            if not (np.isfinite(q).all() and np.isfinite(qd).all()
                    and np.isfinite(currents).all()):
                self._warn(f"NaN/Inf in the {arm.name} arm's joint states or currents: sample "
                           "ignored")
                continue
            self._last_q[arm.name] = (q, qd)
            currents_by_arm[arm.name] = currents
        self._cycle(t_s, currents_by_arm)

    def _cycle(self, now_s: float, currents_by_arm: dict, fresh: bool = True) -> None:
        names, currents = [], []
        positions_out: list[tuple[_Arm, ArmCommand]] = []
        with self._lock:
            for arm in self._arms.values():
                if arm.name not in self._last_q:
                    continue
                q, qd = self._last_q[arm.name]
                measured = currents_by_arm.get(arm.name)
                stamp_s = now_s
                if measured is None:  # watchdog: the last sample, as old as it is
                    measured, stamp_s = arm.last_currents, self._js_stamp_s
                    if fresh or measured is None:
                        continue  # a sample without this arm's data: nothing to do
                arm.last_currents = measured
                try:
                    cmd = arm.controller.update(now_s, q, qd, measured,
                                                positions_stamp_s=stamp_s,
                                                currents_stamp_s=stamp_s)
                except (ComplianceError, ValueError) as exc:
                    self._warn(f"{arm.name} arm: {exc}")
                    continue
                for text in cmd.messages:
                    self._warn(text)
                arm.last = cmd
                if cmd.currents_a is not None:
                    names.extend(cmd.joint_names)
                    currents.extend(cmd.currents_a.tolist())
                else:
                    positions_out.append((arm, cmd))
        stamp = _stamp(now_s)
        if names:
            out = JointState(name=names, effort=currents)
            out.header.stamp = stamp
            self._current_pub.publish(out)
        for arm, cmd in positions_out:
            self._publish_position(arm, cmd, stamp)
        for arm in self._arms.values():
            if arm.last is not None and arm.last.stamp_s == now_s:
                self._publish_state(arm, arm.last, stamp)
                self._check_contact(arm, arm.last, stamp)

    def _publish_position(self, arm: _Arm, cmd: ArmCommand, stamp) -> None:
        first = arm.last_mode is None
        changed = (arm.last_position_command is None or cmd.mode != arm.last_mode
                   or not np.allclose(cmd.positions_rad, arm.last_position_command,
                                      atol=1e-6))
        arm.last_mode = cmd.mode
        now = time.monotonic()
        if first and cmd.mode == "hold":
            # At start-up the joints already hold wherever they are: do not interrupt
            # whatever commanded them.
            arm.last_position_command = cmd.positions_rad.copy()
            arm.last_position_wall_s = now
            return
        stale_resend = now - arm.last_position_wall_s > self._p["position_refresh_s"]
        if not changed and not (cmd.mode == "hold" and stale_resend and not cmd.inputs_fresh):
            return
        arm.last_position_command = cmd.positions_rad.copy()
        arm.last_position_wall_s = now
        out = JointState(name=list(cmd.joint_names), position=cmd.positions_rad.tolist())
        out.header.stamp = stamp
        self._position_pub.publish(out)

    def _publish_state(self, arm: _Arm, cmd: ArmCommand, stamp) -> None:
        msg = ComplianceState(arm=arm.name, mode=cmd.mode, inputs_fresh=cmd.inputs_fresh,
                              profile_active=cmd.profile_active,
                              target_reached=cmd.target_reached)
        msg.header.stamp = stamp
        msg.header.frame_id = self._p["base_frame"]
        msg.equilibrium_point = _point(cmd.equilibrium_m)
        msg.equilibrium_target = _point(cmd.equilibrium_target_m)
        msg.endpoint_position = _point(cmd.endpoint_position_m)
        msg.deflection_m = _vector(cmd.deflection_m)
        msg.spring_force_n = _vector(cmd.spring_force_n)
        msg.profile_force_n = _vector(cmd.profile_force_n)
        arm.state_pub.publish(msg)

    @staticmethod
    def _horizontal_deflection_m(cmd: ArmCommand) -> np.ndarray:
        return np.array([cmd.deflection_m[0], cmd.deflection_m[1], 0.0])

    def _check_contact(self, arm: _Arm, cmd: ArmCommand, stamp) -> None:
        """A deflection contact: the horizontal deflection of a compliant arm (from where it
        rested when last re-armed) crossed the threshold (hysteresis, at most one event per
        `contact_min_interval_s`; ubot5_force's ContactDetector)."""
        p = self._p
        with self._contacts_lock:
            if cmd.mode != "compliant":
                self._contacts.reset(arm.name)
                return
            try:
                found = self._contacts.update(arm.name, cmd.stamp_s,
                                              self._horizontal_deflection_m(cmd),
                                              cmd.endpoint_position_m)
            except ContactDetectorError as exc:
                self._warn(f"{arm.name} arm: deflection contact: {exc}")
                return
        if found is None:
            return
        event = ContactEvent(arm=arm.name, source="deflection",
                             force_magnitude_n=float(np.linalg.norm(cmd.spring_force_n)),
                             deflection_m=float(np.linalg.norm(cmd.deflection_m)))
        event.header.stamp = stamp
        event.header.frame_id = p["base_frame"]
        event.contact_point = _point(found.contact_point_m)
        event.contact_normal = _vector(found.contact_normal)
        event.force_n = _vector(-cmd.spring_force_n)  # the object's force balances the spring
        self._event_pub.publish(event)

    def _on_rearm_contacts(self, request, response):
        """Measure each compliant arm's deflection contacts from where it rests now."""
        rearmed = []
        with self._lock, self._contacts_lock:
            for arm in self._arms.values():
                cmd = arm.last
                if cmd is None or cmd.mode != "compliant":
                    continue
                self._contacts.rearm(arm.name, self._horizontal_deflection_m(cmd))
                rearmed.append(f"{arm.name} ({1000 * np.linalg.norm(cmd.deflection_m[:2]):.0f}"
                               " mm)")
        response.success = True
        response.message = ("re-armed " + ", ".join(rearmed)) if rearmed else (
            "no compliant arm to re-arm")
        return response

    def _input_age_s(self) -> float:
        """Age of the last sensor pair [s]: wall time since it arrived, or (age_reference
        "clock", with use_sim_time against the simulator) the node clock minus its stamp."""
        if self._p["age_reference"] == "clock":
            return self.get_clock().now().nanoseconds * 1e-9 - self._js_stamp_s
        return time.monotonic() - self._js_wall_s

    def _on_watchdog(self) -> None:
        """Inputs stopped: run the cycle on the last sample so the arms hold and say so."""
        if self._js_stamp_s is None:
            return
        age = self._input_age_s()
        if age <= self._p["watchdog_timeout_s"]:
            return
        self._cycle(self._js_stamp_s + age, {}, fresh=False)

    # Targets, modes, profiles ----------------------------------------------------------------
    def _check_frame(self, frame_id: str, what: str) -> bool:
        if frame_id not in ("", self._p["base_frame"]):
            self._warn(f"{what} in frame '{frame_id}' rejected: targets must be in "
                       f"'{self._p['base_frame']}'")
            return False
        return True

    def _on_target(self, arm: _Arm, msg: PointStamped, kind: str) -> None:
        if not self._check_frame(msg.header.frame_id, f"{arm.ns}/{kind}_target"):
            return
        point = (msg.point.x, msg.point.y, msg.point.z)
        try:
            with self._lock:
                if kind == "equilibrium":
                    arm.controller.set_equilibrium_target(point)
                else:
                    arm.controller.set_endpoint_target(point)
        except (ComplianceError, EndpointTargetError) as exc:
            self._warn(f"{arm.ns}/{kind}_target rejected: {exc}")

    def _on_set_mode(self, arm: _Arm, request, response):
        mode = request.mode.strip().lower()
        if mode not in MODES:
            response.success = False
            response.message = f"unknown mode '{request.mode}' (expected one of {MODES})"
            return response
        with self._lock:
            arm.controller.set_mode(mode)
            fresh = arm.last is None or arm.last.inputs_fresh
        response.success = True
        response.message = (f"{arm.name} arm: {mode}" if fresh else
                            f"{arm.name} arm: {mode} requested; holding until the inputs are "
                            "fresh")
        self.get_logger().info(response.message)
        return response

    def _on_profile_goal(self, arm: _Arm, goal) -> GoalResponse:
        values = (goal.direction.x, goal.direction.y, goal.direction.z, goal.magnitude_n,
                  goal.ramp_s, goal.hold_s)
        if not all(math.isfinite(v) for v in values):
            self._warn(f"{arm.ns}/apply_force_profile: NaN/Inf in the goal: rejected")
            return GoalResponse.REJECT
        if arm.profile_busy:
            self._warn(f"{arm.ns}/apply_force_profile: a profile is running: rejected")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _execute_profile(self, arm: _Arm, goal_handle):
        goal = goal_handle.request
        result = ApplyForceProfile.Result()
        direction = (goal.direction.x, goal.direction.y, goal.direction.z)
        with self._lock:
            last = arm.last
            try:
                if last is None or not last.inputs_fresh:
                    raise ComplianceError("no fresh sensor data")
                if last.mode != "compliant":
                    raise ComplianceError(f"the arm is in {last.mode} mode, not compliant")
                profile = arm.controller.start_force_profile(
                    direction, goal.magnitude_n, goal.ramp_s, goal.hold_s, last.stamp_s)
            except ComplianceError as exc:
                result.success, result.message = False, str(exc)
                goal_handle.abort()
                return result
            arm.profile_busy = True
            result.endpoint_position_start = _point(last.endpoint_position_m)
        peak = None
        outcome = "done"
        last_stamp, last_progress_wall = last.stamp_s, time.monotonic()
        try:
            while rclpy.ok(context=self.context):
                time.sleep(POLL_S)
                with self._lock:
                    cmd = arm.last
                    active = arm.controller.force_profile is profile
                if goal_handle.is_cancel_requested and outcome == "done":
                    outcome = "cancelled"
                    with self._lock:
                        arm.controller.cancel_force_profile(cmd.stamp_s)
                        profile = arm.controller.force_profile
                    if profile is None:
                        break
                    continue
                if cmd.mode != "compliant":
                    outcome = f"the arm left compliant mode ({cmd.mode})"
                    break
                if peak is None and cmd.stamp_s >= profile.hold_end_s:
                    peak = cmd.endpoint_position_m
                if not active:
                    break
                if cmd.stamp_s != last_stamp:
                    last_stamp, last_progress_wall = cmd.stamp_s, time.monotonic()
                elif time.monotonic() - last_progress_wall > SENSOR_STALL_S:
                    outcome = f"sensor time stopped for {SENSOR_STALL_S:g} s"
                    with self._lock:
                        arm.controller.cancel_force_profile(cmd.stamp_s)
                    break
                goal_handle.publish_feedback(ApplyForceProfile.Feedback(
                    force_n=float(profile.magnitude_at(cmd.stamp_s)),
                    endpoint_position=_point(cmd.endpoint_position_m)))
        finally:
            arm.profile_busy = False
        result.endpoint_position_peak = _point(peak if peak is not None
                                               else cmd.endpoint_position_m)
        result.endpoint_position_end = _point(cmd.endpoint_position_m)
        result.message = outcome
        result.success = outcome == "done"
        if outcome == "cancelled":
            goal_handle.canceled()
        elif result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result


def main(args=None) -> None:
    run_node("compliance_controller_node", ComplianceControllerNode,
             make_executor=lambda node: MultiThreadedExecutor(num_threads=4),
             startup_errors=(ParameterRangeError, InvalidParameterTypeException,
                             GainsFileError), args=args)


if __name__ == "__main__":
    main()
