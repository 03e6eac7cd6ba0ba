"""Node: the motor interface (issue 3): taring, stiction routine, winding temperatures.

Thin ROS layer over the ROS-free cores (motor_model, tare, stiction_routine, thermal_model).

Subscribes  joint_states, motor_currents (sensor_msgs/JointState, sensor QoS; paired by stamp),
            joint_position_commands (to know the references the joints hold)
Publishes   {arm}_arm/tare_state (ubot5_interfaces/TareState, transient local),
            motor_temperatures (JointState, effort = modelled winding temperature [C], 10 Hz),
            motor_current_limits (JointState, effort = allowed current [A], 10 Hz),
            joint_position_commands (while a stiction routine runs)
Services    {arm}_arm/tare (std_srvs/Trigger)
Actions     {arm}_arm/reduce_stiction (ubot5_interfaces/action/ReduceStiction)

The subscriptions belong to a hidden companion node, `_motor_interface_node_companion`, spun in
a thread of its own (ubot5_node_support.companion_node); the services, the actions and the
status timer stay on this node's multi-threaded executor.
"""

from __future__ import annotations

import functools
import math
import threading
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from ubot5_description.actuators import ActuatorTableError, load_actuator_table
from ubot5_description.joint_torque_gains import GainsFileError, load_configured_gains
from ubot5_interfaces.action import ReduceStiction
from ubot5_interfaces.msg import TareState
from ubot5_node_support.companion_node import CompanionNode
from ubot5_node_support.log_throttle import KeyedThrottle
from ubot5_node_support.node_main import run_node
from ubot5_node_support.parameters import declare_described

from ubot5_driver.motor_model import MotorModel, MotorModelError
from ubot5_driver.stiction_routine import StictionRoutine, StictionRoutineError
from ubot5_driver.tare import Tare, TareError, TareRecorder
from ubot5_driver.thermal_model import ThermalModel, limit_currents

ARM_JOINTS = ("tilt", "pan", "twist", "elbow")
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
POLL_S = 0.02


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _stamp(t_s: float) -> Time:
    ns = round(t_s * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class _Arm:
    def __init__(self, name, joints, recorder, routine_settings):
        self.name = name
        self.joints = tuple(joints)
        self.recorder: TareRecorder = recorder
        self.routine: StictionRoutine | None = None
        self.routine_settings = routine_settings
        self.tare_busy = False
        self.state_pub = None
        self.breakaway_pub = None


class MotorInterfaceNode(Node):
    def __init__(self):
        super().__init__("motor_interface_node")
        self._throttle = KeyedThrottle(2.0)
        self._lock = threading.Lock()
        p = self._declare_parameters()
        self._p = p
        table = load_actuator_table()
        gains = self._load_gains(p["calibration_file"])
        self._group = ReentrantCallbackGroup()
        self._arms: dict[str, _Arm] = {}
        for arm in p["arms"]:
            joints = p["joints"][arm]
            model = MotorModel(table, gains, joints)
            recorder = TareRecorder(joints, model, window_s=p["tare_window_s"],
                                    slope_threshold_a_per_s=p["tare_slope_threshold_a_per_s"],
                                    still_rad=p["tare_still_rad"],
                                    max_wait_s=p["tare_max_wait_s"],
                                    average_s=p["tare_average_s"])
            self._arms[arm] = _Arm(arm, joints, recorder, {
                "move_threshold_rad": p["stiction_move_threshold_rad"],
                "ramp_rate_rad_s": p["stiction_ramp_rate_rad_s"],
                "settle_s": p["stiction_settle_s"], "timeout_s": p["stiction_timeout_s"]})
        self._table = table
        self._thermal: ThermalModel | None = None
        self._thermal_names: tuple[str, ...] = ()
        self._thermal_index_key = None
        self._thermal_index = None
        self._last_thermal_t: float | None = None
        self._last_currents: dict[str, float] = {}
        self._latest_js: JointState | None = None
        self._latest_mc: JointState | None = None
        self._last_pair_stamp: float | None = None
        self._last_sample_wall = -math.inf
        self._last_sample_t: float | None = None
        self._positions: dict[str, float] = {}
        self._references: dict[str, float] = {}
        self._index_cache: dict[tuple, dict[str, np.ndarray]] = {}

        self._cmd_pub = self.create_publisher(JointState, "joint_position_commands", COMMAND_QOS)
        # Current gateway: controllers request currents here; they reach the motors limited
        # by the thermal model (thesis 2.5.3).
        self._current_pub = self.create_publisher(JointState, "joint_current_commands",
                                                  COMMAND_QOS)
        self._temp_pub = self.create_publisher(JointState, "motor_temperatures", 10)
        self._limit_pub = self.create_publisher(JointState, "motor_current_limits", 10)
        # The 500 Hz inputs and the command streams, in a thread of their own: the tare and
        # stiction callbacks below block while they wait for them.
        self._companion = CompanionNode(self)
        for topic, callback, qos in (
                ("joint_states", self._on_joint_states, qos_profile_sensor_data),
                ("motor_currents", self._on_motor_currents, qos_profile_sensor_data),
                ("joint_position_commands", self._on_commands, COMMAND_QOS),
                ("joint_current_requests", self._on_current_requests, COMMAND_QOS)):
            self._companion.subscribe(JointState, topic, callback, qos)
        for arm in self._arms.values():
            arm.state_pub = self.create_publisher(TareState, f"{arm.name}_arm/tare_state",
                                                  LATCHED_QOS)
            arm.state_pub.publish(TareState(arm=arm.name))  # never tared
            arm.breakaway_pub = self.create_publisher(
                JointState, f"{arm.name}_arm/breakaway_load", LATCHED_QOS)
            self.create_service(Trigger, f"{arm.name}_arm/tare",
                                lambda req, res, a=arm: self._on_tare(a, req, res),
                                callback_group=self._group)
            ActionServer(self, ReduceStiction, f"{arm.name}_arm/reduce_stiction",
                         execute_callback=lambda goal, a=arm: self._execute_stiction(a, goal),
                         goal_callback=lambda goal, a=arm: self._on_goal(a, goal),
                         cancel_callback=lambda _goal: CancelResponse.ACCEPT,
                         callback_group=self._group)
        self.create_timer(1.0 / p["status_rate_hz"], self._on_status_timer,
                          callback_group=MutuallyExclusiveCallbackGroup())
        self._companion.start()
        arms = ", ".join(f"{a.name}: {list(a.joints)}" for a in self._arms.values())
        self.get_logger().info(f"motor interface up ({arms}); gains from {self._gains_source}")

    def destroy_node(self):
        self._companion.stop()
        return super().destroy_node()

    # Parameters ------------------------------------------------------------------------------
    def _declare_parameters(self) -> dict:
        declare = functools.partial(declare_described, self)

        p = {
            "arms": list(declare("arms", ["left", "right"], "arms served: left and/or right")),
            "calibration_file": declare(
                "calibration_file", "",
                "joint torque gains YAML (gain_calibration); empty = the package's "
                "config/joint_torque_gains.yaml (uncalibrated 1.0)"),
            "max_input_age_s": declare("max_input_age_s", 0.05,
                                       "joint_states/motor_currents older than this are stale "
                                       "(wall time since receipt) [s]", 0.001, 10.0),
            "status_rate_hz": declare("status_rate_hz", 10.0,
                                      "motor_temperatures / motor_current_limits rate [Hz]",
                                      0.1, 100.0),
            "thermal_horizon_s": declare("thermal_horizon_s", 5.0,
                                         "allowed current: held this long it keeps the winding "
                                         "under its limit [s]", 0.1, 600.0),
            "tare_settle": declare("tare_settle", True,
                                   "tare waits for the current readings to settle"),
            "tare_max_wait_s": declare("tare_max_wait_s", 30.0,
                                       "longest wait for settling [s]", 0.0, 600.0),
            "tare_window_s": declare("tare_window_s", 2.0,
                                     "settling window and averaging window of a settled tare "
                                     "[s]", 0.05, 60.0),
            "tare_slope_threshold_a_per_s": declare(
                "tare_slope_threshold_a_per_s", 0.002,
                "settled when every current's slope over the window is below this [A/s]",
                1e-6, 10.0),
            "tare_still_rad": declare("tare_still_rad", 0.001,
                                      "settled only if no joint moved more than this over the "
                                      "window [rad]", 1e-6, 1.0),
            "tare_average_s": declare("tare_average_s", 0.2,
                                      "averaging window of an immediate tare [s]", 0.002, 10.0),
            "stiction_move_threshold_rad": declare(
                "stiction_move_threshold_rad", 0.003,
                "stiction routine: motion that counts as breakaway [rad]", 1e-5, 0.1),
            "stiction_ramp_rate_rad_s": declare("stiction_ramp_rate_rad_s", 0.01,
                                                "stiction routine: reference ramp rate [rad/s]",
                                                1e-4, 1.0),
            "stiction_settle_s": declare("stiction_settle_s", 0.8,
                                         "stiction routine: rest before ramps / after returns "
                                         "[s]", 0.01, 10.0),
            "stiction_timeout_s": declare("stiction_timeout_s", 10.0,
                                          "stiction routine: longest ramp per direction [s]",
                                          0.1, 120.0),
        }
        known = ("left", "right")
        if not p["arms"] or any(a not in known for a in p["arms"]) or len(set(p["arms"])) != len(
                p["arms"]):
            raise ValueError(f"arms must be distinct values of {known}, got {p['arms']}")
        p["joints"] = {}
        for arm in p["arms"]:
            default = [f"{arm}_arm_{j}_joint" for j in ARM_JOINTS]
            joints = [j for j in declare(f"{arm}_arm_joints", [""],
                                         f"joints of the {arm} arm, proximal to distal; empty "
                                         f"= {default}") if j]
            joints = joints or default
            if len(set(joints)) != len(joints):
                raise ValueError(f"{arm}_arm_joints repeats a joint: {joints}")
            p["joints"][arm] = joints
        if p["tare_max_wait_s"] < 0:
            raise ValueError("tare_max_wait_s must be >= 0")
        p["tare_max_wait_s"] = max(p["tare_max_wait_s"], 1e-3)
        return p

    def _load_gains(self, path_text: str):
        configured = load_configured_gains(path_text)
        if configured.warning:
            self.get_logger().warning(configured.warning)
        self._gains_source = configured.source
        return configured.gains

    # Logging ---------------------------------------------------------------------------------
    def _warn(self, text: str) -> None:
        admitted = self._throttle.admit(text)
        if admitted is not None:
            self.get_logger().warning(admitted)

    # Sensor input ----------------------------------------------------------------------------
    def _on_joint_states(self, msg: JointState) -> None:
        self._latest_js = msg
        self._try_pair()

    def _on_motor_currents(self, msg: JointState) -> None:
        self._latest_mc = msg
        self._try_pair()

    def _on_commands(self, msg: JointState) -> None:
        if len(msg.name) != len(msg.position):
            return  # the simulator warns about it; it holds nothing we can use
        with self._lock:
            for name, value in zip(msg.name, msg.position):
                if math.isfinite(value):
                    self._references[name] = float(value)

    def _indices(self, names, joints) -> np.ndarray | None:
        key = (tuple(names), tuple(joints))
        idx = self._index_cache.get(key)
        if idx is None:
            lookup = {n: i for i, n in enumerate(names)}
            missing = [j for j in joints if j not in lookup]
            if missing:
                return None
            idx = np.array([lookup[j] for j in joints], dtype=int)
            if len(self._index_cache) > 50:
                self._index_cache.clear()
            self._index_cache[key] = idx
        return idx

    def _try_pair(self) -> None:
        js, mc = self._latest_js, self._latest_mc
        if js is None or mc is None:
            return
        t_js, t_mc = _stamp_s(js.header.stamp), _stamp_s(mc.header.stamp)
        if t_js != t_mc or t_js == self._last_pair_stamp:
            if abs(t_js - t_mc) > 0.5:
                self._warn(f"joint_states and motor_currents stamps differ by "
                           f"{abs(t_js - t_mc):.3f} s")
            return
        self._last_pair_stamp = t_js
        if len(js.position) != len(js.name):
            self._warn(f"joint_states: {len(js.name)} names but {len(js.position)} positions: "
                       "ignored")
            return
        if len(mc.effort) != len(mc.name):
            self._warn(f"motor_currents: {len(mc.name)} names but {len(mc.effort)} efforts: "
                       "ignored")
            return
        positions = np.asarray(js.position, dtype=float)
        currents = np.asarray(mc.effort, dtype=float)
        self._process(t_js, list(js.name), positions, list(mc.name), currents)

    def _process(self, t_s, pos_names, positions, cur_names, currents) -> None:
        commands = []
        with self._lock:
            if self._last_sample_t is not None and t_s < self._last_sample_t:
                self.get_logger().info("sensor time went backwards (simulator reset?): "
                                       "history cleared")
                self._last_thermal_t = None
            self._last_sample_t = t_s
            self._last_sample_wall = time.monotonic()
            self._update_thermal(t_s, cur_names, currents)
            for arm in self._arms.values():
                qi = self._indices(pos_names, arm.joints)
                ci = self._indices(cur_names, arm.joints)
                if qi is None or ci is None:
                    self._warn(f"joint_states/motor_currents lack joints of the {arm.name} "
                               f"arm {list(arm.joints)}")
                    continue
                q, i = positions[qi], currents[ci]
                if not (np.all(np.isfinite(q)) and np.all(np.isfinite(i))):
                    self._warn(f"NaN/Inf in the {arm.name} arm's positions or currents: "
                               "sample ignored")
                    continue
                for name, value in zip(arm.joints, q):
                    self._positions[name] = float(value)
                try:
                    arm.recorder.add(t_s, q, i)
                except TareError as exc:
                    self._warn(f"{arm.name} arm tare: {exc}")
                routine = arm.routine
                if routine is not None and not routine.done:
                    try:
                        refs = routine.update(t_s, q, i)
                    except StictionRoutineError as exc:
                        self._warn(f"{arm.name} arm stiction routine: {exc}")
                        refs = None
                    if refs:
                        commands.append(refs)
                        self._references.update(refs)
        for refs in commands:
            self._cmd_pub.publish(JointState(name=list(refs), position=list(refs.values())))

    def _update_thermal(self, t_s, names, currents) -> None:
        if self._thermal is None or self._thermal_index_key != tuple(names):
            usable = [n for n in names if n in self._table.joint_names]
            if not usable:
                self._warn("motor_currents names no joint of the actuator table")
                return
            if self._thermal is None or tuple(usable) != self._thermal_names:
                self._thermal = ThermalModel(self._table, usable,
                                             horizon_s=self._p["thermal_horizon_s"])
                self._thermal_names = tuple(usable)
            self._thermal_index_key = tuple(names)
            lookup = {n: i for i, n in enumerate(names)}
            self._thermal_index = np.array([lookup[n] for n in self._thermal_names])
        values = currents[self._thermal_index]
        if not np.all(np.isfinite(values)):
            self._warn("NaN/Inf motor currents: thermal model not updated")
            return
        if self._last_thermal_t is not None:
            dt = t_s - self._last_thermal_t
            if dt > 0:
                self._thermal.update(values, min(dt, 1.0))
        self._last_thermal_t = t_s

    def _on_current_requests(self, msg: JointState) -> None:
        """Forward current requests [A] to the motors, clipped to the thermal allowance."""
        names = list(msg.name)
        unknown = [n for n in names if n not in self._table.joint_names]
        if unknown or len(msg.effort) != len(names):
            self._warn(f"current request rejected: unknown joints {unknown}" if unknown else
                       f"current request rejected: {len(names)} names, {len(msg.effort)} values")
            return
        with self._lock:
            if self._thermal is not None and set(names) <= set(self._thermal_names):
                allowed_all = dict(zip(self._thermal_names, self._thermal.allowed_current_a()))
                allowed = np.array([allowed_all[n] for n in names])
            else:  # no currents seen yet: the continuous ratings
                allowed = self._table.subset(names).continuous_current_a
        try:
            limited, clipped = limit_currents(msg.effort, allowed)
        except ValueError as exc:
            self._warn(f"current request rejected: {exc}")
            return
        if clipped.any():
            self._warn("thermal limit: " + ", ".join(
                f"{n} {r:+.2f} A -> {c:+.2f} A" for n, r, c, m in
                zip(names, msg.effort, limited, clipped) if m))
        out = JointState(name=names, effort=limited.tolist())
        out.header = msg.header
        self._current_pub.publish(out)

    def _fresh(self) -> tuple[bool, float]:
        age = time.monotonic() - self._last_sample_wall
        return age <= self._p["max_input_age_s"], age

    def _wait_fresh(self, grace_s: float = 0.5) -> tuple[bool, float]:
        """Fresh input now, or within `grace_s` (a request callback may wait: the input
        comes in on the companion's thread)."""
        deadline = time.monotonic() + grace_s
        fresh, age = self._fresh()
        while not fresh and time.monotonic() < deadline:
            time.sleep(0.005)
            fresh, age = self._fresh()
        return fresh, age

    # Status ----------------------------------------------------------------------------------
    def _on_status_timer(self) -> None:
        with self._lock:
            if self._thermal is None or self._last_sample_t is None:
                return
            names = list(self._thermal_names)
            temps = self._thermal.temperatures_c
            limits = self._thermal.allowed_current_a()
            stamp = _stamp(self._last_sample_t)
        fresh, age = self._fresh()
        if not fresh and math.isfinite(age):
            self._warn(f"sensor input stale ({age * 1000:.0f} ms old): thermal model holds")
        for pub, values in ((self._temp_pub, temps), (self._limit_pub, limits)):
            msg = JointState(name=names, effort=values.tolist())
            msg.header.stamp = stamp
            pub.publish(msg)

    # Tare ------------------------------------------------------------------------------------
    def _on_tare(self, arm: _Arm, request, response):
        fresh, age = self._wait_fresh()
        if not fresh:
            response.success = False
            max_ms = self._p["max_input_age_s"] * 1000
            response.message = (f"no fresh joint_states/motor_currents (last "
                                f"{age * 1000:.0f} ms ago, max {max_ms:.0f} ms): not tared")
            self._warn(f"{arm.name} arm tare refused: {response.message}")
            return response
        with self._lock:
            if arm.routine is not None and not arm.routine.done:
                response.success = False
                response.message = "the stiction routine is running on this arm: not tared"
                return response
            if arm.tare_busy:
                response.success = False
                response.message = "a tare of this arm is already in progress"
                return response
            arm.tare_busy = True
        try:
            tare = self._take_tare(arm)
        finally:
            arm.tare_busy = False
        if isinstance(tare, str):
            response.success = False
            response.message = tare
            self._warn(f"{arm.name} arm tare failed: {tare}")
            return response
        self._publish_tare(arm, tare)
        how = ("settled" if tare.settled else
               ("did not settle (max wait)" if self._p["tare_settle"] else "no settling asked"))
        response.success = True
        response.message = (f"{arm.name} arm tared after waiting {tare.settle_wait_s:.1f} s, "
                            f"{how}; currents [A] {np.round(tare.currents_a, 4).tolist()}, "
                            f"torques [N m] {np.round(tare.torques_nm, 4).tolist()}")
        self.get_logger().info(response.message)
        return response

    def _take_tare(self, arm: _Arm) -> Tare | str:
        if not self._p["tare_settle"]:
            with self._lock:
                try:
                    return arm.recorder.tare_now()
                except TareError as exc:
                    return str(exc)
        with self._lock:
            try:
                arm.recorder.begin()
            except TareError as exc:
                return str(exc)
        # Sensor time may run slower than wall time (real_time_factor < 1): a generous wall
        # deadline, and an abort if the data stop.
        deadline = time.monotonic() + 3.0 * self._p["tare_max_wait_s"] + 5.0
        while rclpy.ok(context=self.context):
            with self._lock:
                try:
                    tare = arm.recorder.poll()
                except TareError as exc:  # history cleared (time went backwards)
                    return str(exc)
            if tare is not None:
                return tare
            fresh, age = self._fresh()
            if age > 1.0:
                return f"sensor data stopped ({age:.1f} s) while waiting to settle"
            if time.monotonic() > deadline:
                return "sensor time did not advance enough to settle"
            time.sleep(POLL_S)
        return "shutting down"

    def _publish_tare(self, arm: _Arm, tare: Tare) -> None:
        msg = TareState(arm=arm.name, joint_names=list(tare.joint_names),
                        positions_rad=tare.positions_rad.tolist(),
                        torques_nm=tare.torques_nm.tolist(),
                        currents_a=tare.currents_a.tolist(),
                        settle_wait_s=float(tare.settle_wait_s), settled=bool(tare.settled))
        msg.header.stamp = _stamp(tare.stamp_s)
        arm.state_pub.publish(msg)

    # Stiction routine ------------------------------------------------------------------------
    def _on_goal(self, arm: _Arm, goal) -> GoalResponse:
        if goal.arm and goal.arm != arm.name:
            self._warn(f"{arm.name}_arm/reduce_stiction: goal for arm '{goal.arm}' rejected")
            return GoalResponse.REJECT
        values = (goal.move_threshold_rad, goal.ramp_rate_rad_s)
        if not all(math.isfinite(v) and v >= 0 for v in values):
            self._warn(f"{arm.name}_arm/reduce_stiction: invalid goal {values} rejected")
            return GoalResponse.REJECT
        with self._lock:
            if arm.routine is not None and not arm.routine.done:
                self._warn(f"{arm.name}_arm/reduce_stiction: already running, goal rejected")
                return GoalResponse.REJECT
            if arm.tare_busy:
                self._warn(f"{arm.name}_arm/reduce_stiction: a tare is in progress, rejected")
                return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _publish_breakaway_load(self, arm: _Arm, res) -> None:
        """The load torque each joint holds, from its two breakaway currents (thesis 3.2 with
        the gearbox's drive/back-drive asymmetry undone): friction-free static torques."""
        load = arm.recorder.model.breakaway_load(res.high_current_a, res.low_current_a).load_nm
        with self._lock:
            stamp = _stamp(self._last_sample_t or 0.0)
        msg = JointState(name=list(arm.joints), position=_floats(res.final_position_rad),
                         effort=_floats(load))
        msg.header.stamp = stamp
        arm.breakaway_pub.publish(msg)

    def _execute_stiction(self, arm: _Arm, goal_handle):
        goal = goal_handle.request
        settings = dict(arm.routine_settings)
        if goal.move_threshold_rad > 0:
            settings["move_threshold_rad"] = goal.move_threshold_rad
        if goal.ramp_rate_rad_s > 0:
            settings["ramp_rate_rad_s"] = goal.ramp_rate_rad_s
        result = ReduceStiction.Result(joint_names=list(arm.joints))
        fresh, age = self._wait_fresh()
        with self._lock:
            refs = self._references
            start = ({j: refs[j] for j in arm.joints} if all(j in refs for j in arm.joints)
                     else None)
            if start is None:
                # Unknown references: start from where the joints are (a step of the hold
                # reference; the first settle lets them come to rest).
                start = {j: self._positions[j] for j in arm.joints if j in self._positions}
                if len(start) != len(arm.joints):
                    start = None
            try:
                routine = StictionRoutine(arm.joints, start_references_rad=start, **settings)
            except StictionRoutineError as exc:
                result.success, result.message = False, str(exc)
                goal_handle.abort()
                return result
            if not fresh or start is None:
                result.success = False
                result.message = f"no fresh sensor data ({age * 1000:.0f} ms old)"
                goal_handle.abort()
                return result
            arm.routine = routine
        n = len(arm.joints)
        per_joint = 2 * settings["timeout_s"] + 6 * settings["settle_s"]
        deadline = time.monotonic() + 3.0 * n * per_joint + 10.0
        last_feedback = None
        outcome = "done"
        while rclpy.ok(context=self.context):
            time.sleep(POLL_S)
            if goal_handle.is_cancel_requested:
                outcome = "cancelled"
                break
            fresh, age = self._fresh()
            if age > 1.0:
                outcome = f"sensor data stopped ({age:.1f} s)"
                break
            if time.monotonic() > deadline:
                outcome = "sensor time did not advance enough to finish"
                break
            with self._lock:
                done = routine.done
                feedback = (routine.joint_index, routine.phase)
            if done:
                break
            if feedback != last_feedback:
                last_feedback = feedback
                goal_handle.publish_feedback(ReduceStiction.Feedback(
                    joint_name=arm.joints[feedback[0]], joint_index=feedback[0],
                    joint_count=n, phase=feedback[1]))
        if outcome != "done":
            with self._lock:
                restore = routine.cancel()
            if restore:
                self._cmd_pub.publish(JointState(name=list(restore),
                                                 position=list(restore.values())))
        with self._lock:
            arm.routine = None
        res = routine.result
        result.low_error_rad = _floats(res.low_error_rad)
        result.high_error_rad = _floats(res.high_error_rad)
        result.low_current_a = _floats(res.low_current_a)
        result.high_current_a = _floats(res.high_current_a)
        result.duration_s = float(res.duration_s)
        if outcome == "cancelled":
            result.success, result.message = False, res.message
            goal_handle.canceled()
        elif outcome != "done":
            result.success = False
            result.message = f"{outcome}: start references restored"
            goal_handle.abort()
        else:
            result.success, result.message = res.success, res.message
            if res.success:
                self._publish_breakaway_load(arm, res)
                goal_handle.succeed()
            else:
                goal_handle.abort()
        text = f"{arm.name} arm reduce_stiction: {result.message}"
        # One call site per severity: rclpy refuses a second severity at the same line.
        if result.success:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        return result


def _floats(values) -> list[float]:
    return [float(v) for v in values]


def main(args=None) -> None:
    run_node("motor_interface_node", MotorInterfaceNode,
             make_executor=lambda node: MultiThreadedExecutor(num_threads=4),
             startup_errors=(ValueError, ActuatorTableError, GainsFileError,
                             MotorModelError), args=args)


if __name__ == "__main__":
    main()
