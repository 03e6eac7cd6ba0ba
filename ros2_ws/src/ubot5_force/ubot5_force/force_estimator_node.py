"""ROS 2 node around `ForceEstimator`: endpoint wrenches and contact events from motor currents.

Topics (relative names, so namespaces and remapping work):
  in   joint_states            sensor_msgs/JointState (sensor QoS): encoder positions/velocities
  in   motor_currents          sensor_msgs/JointState (sensor QoS): effort = measured current [A]
       (paired with joint_states by identical header stamps)
  in   left_arm/tare_state, right_arm/tare_state  ubot5_interfaces/TareState (transient local)
  out  left_arm/wrench, right_arm/wrench           geometry_msgs/WrenchStamped (sensor QoS):
       force on the end-effector [N] in `base_frame_id`, stamp = the input stamp, torque = 0
  out  left_arm/wrench_filtered, right_arm/wrench_filtered  low-pass filtered, same frame
  out  contact_events          ubot5_interfaces/ContactEvent (reliable)
  in   imu                     sensor_msgs/Imu (sensor QoS): chassis gyro and accelerometer
  out  left_arm/wrench_gravity, right_arm/wrench_gravity  WrenchStamped (sensor QoS): the raw
       wrench rotated into the gravity-aligned `gravity_frame_id` (base_link's origin and
       yaw, z up against gravity), published after the raw and filtered wrenches and only
       while the tilt is fresh (an IMU sample within `max_tilt_age_s` of the wrench's stamp)

Tilt: the node estimates the base's roll and pitch from the IMU itself (ubot5_force
tilt_estimator: gyro integrated, accelerometer correction, gyro bias learned, the axle's
acceleration from the wheel encoders in joint_states removed); it exists in every mode
(stand, drive, balance) and runs at the sensor rate. With `gravity_from_tilt` the model's
gravity follows the tilt (in base axes) whenever it moved by more than `gravity_update_rad`,
so the gravity compensation holds on a pitching base; a stale tilt keeps the last gravity.

Until an arm's tare_state arrives, the node tares the arm on its first good sample (and logs
it). Each pair is processed in the subscription callback that completes it (one thread;
rclpy's EventsExecutor by default, parameter `executor`). Malformed, non-finite, mismatched
or stale inputs produce no wrench: a throttled warning, and processing resumes with the next
good pair.

Input age (`age_reference`): "inputs" (default; works at any real-time factor): a pair is
stale when its first half waited longer than `max_input_age_s` (wall time) for the second, or
its stamp is older than the newest input stamp by more than `max_input_age_s`. "clock": stale
when the node clock minus the stamp exceeds it (run with use_sim_time:=true against the
simulator's /clock).
"""

from __future__ import annotations

import functools
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from ubot5_description.joint_torque_gains import GainsFileError, load_configured_gains
from ubot5_interfaces.msg import ContactEvent, TareState
from ubot5_node_support.executors import freeze_startup_objects, sensor_stream_executor
from ubot5_node_support.log_throttle import KeyedThrottle
from ubot5_node_support.node_main import run_node
from ubot5_node_support.parameters import ParameterRangeError, declare_described

from ubot5_force.arm_model import ARMS
from ubot5_force.contact_detector import ContactDetector, ContactDetectorError
from ubot5_force.force_estimator import (
    METHODS,
    EstimatorConfig,
    ForceEstimator,
    ForceEstimatorError,
    gain_multipliers,
)
from ubot5_force.gravity_frame import StaleTiltError, TiltGate
from ubot5_force.imu_gravity_input import ImuGravityInput, declare_imu_gravity_parameters
from ubot5_force.sliding_contact import SlidingContactError
from ubot5_force.sliding_contact_parameters import declare_sliding_parameters, sliding_config
from ubot5_force.tilt_estimator import TiltEstimatorError

TARE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
AGE_REFERENCES = ("inputs", "clock")
EXECUTORS = ("events", "single")
_PENDING_MAX = 16
_WARN_PERIOD_S = 2.0


class ParameterValueError(ValueError):
    """A parameter out of its documented domain."""


def _malformed(msg: JointState, field: str) -> str:
    """Why a joint message cannot be used (empty when it can): lengths and finite values."""
    values = getattr(msg, field)
    if len(values) != len(msg.name):
        return f"{len(msg.name)} names but {len(values)} {field} values"
    if not np.all(np.isfinite(np.asarray(values, dtype=float))):
        return f"NaN or Inf in {field}"
    return ""


def _stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class ForceEstimatorNode(Node):
    def __init__(self):
        super().__init__("force_estimator_node")
        p = self._declare_parameters()
        self._p = p
        gains = None
        if p["method"] == "project":
            gains = self._load_gains(p["gains_file"])
        try:
            self.estimator = ForceEstimator(EstimatorConfig(
                method=p["method"], damping_m=p["damping_m"],
                singular_threshold_m=p["singular_threshold_m"], dead_band_n=p["dead_band_n"],
                filter_cutoff_hz=p["filter_cutoff_hz"],
                use_momentum_observer=p["use_momentum_observer"],
                observer_gain_per_s=p["observer_gain_per_s"], auto_tare=True,
                max_input_age_s=p["max_input_age_s"]), joint_gains=gains)
            # Static measurements from the driver's breakaway load torques: the first one
            # after a tare is the reference, later ones give {arm}_arm/wrench_static.
            self.static_estimator = ForceEstimator(EstimatorConfig(
                method="project", damping_m=p["damping_m"],
                singular_threshold_m=p["singular_threshold_m"], auto_tare=True,
                max_input_age_s=p["max_input_age_s"]), model=self.estimator.model)
            self.detector = ContactDetector(p["contact_on_threshold_n"],
                                            p["contact_off_threshold_n"],
                                            p["contact_min_interval_s"],
                                            p["end_effector_radius_m"],
                                            sliding=sliding_config(p))
        except (ForceEstimatorError, ContactDetectorError, SlidingContactError) as exc:
            raise ParameterValueError(str(exc)) from exc
        self._max_age_ns = int(p["max_input_age_s"] * 1e9)
        self._use_clock = p["age_reference"] == "clock"
        self._need_velocity = p["use_momentum_observer"] and p["method"] == "project"
        self._pending = {"joint_states": {}, "motor_currents": {}}
        self._newest_ns = -1
        self._throttle = KeyedThrottle(_WARN_PERIOD_S)
        self._failing = False
        self._tare_source = ["none", "none"]
        self.samples = 0
        self.rejected = 0
        self.unpaired = 0
        self._proc_times: list[float] = []
        self._stats_period = p["stats_period_s"]
        self._stats_last = time.monotonic()

        frame = p["base_frame_id"]
        self._wrench = []
        self._wrench_f = []
        self._pubs = []
        for arm in ARMS:
            raw, filt = WrenchStamped(), WrenchStamped()
            raw.header.frame_id = filt.header.frame_id = frame
            self._wrench.append(raw)
            self._wrench_f.append(filt)
            self._pubs.append((
                self.create_publisher(WrenchStamped, f"{arm}_arm/wrench", qos_profile_sensor_data),
                self.create_publisher(WrenchStamped, f"{arm}_arm/wrench_filtered",
                                      qos_profile_sensor_data)))
        self._event_pub = self.create_publisher(ContactEvent, "contact_events", EVENT_QOS)
        self.imu = ImuGravityInput(p)
        self.tilt_gate = TiltGate(p["max_tilt_age_s"])
        self._wrench_g = []
        self._gravity_pubs = []
        for arm in ARMS:
            msg = WrenchStamped()
            msg.header.frame_id = p["gravity_frame_id"]
            self._wrench_g.append(msg)
            self._gravity_pubs.append(self.create_publisher(
                WrenchStamped, f"{arm}_arm/wrench_gravity", qos_profile_sensor_data))
        self.create_subscription(Imu, "imu", self._on_imu, qos_profile_sensor_data)
        input_qos = QoSProfile(depth=p["input_queue_depth"],
                               reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(JointState, "joint_states", self._on_joint_states, input_qos)
        self.create_subscription(JointState, "motor_currents", self._on_motor_currents,
                                 input_qos)
        self._latest_joint_state: JointState | None = None
        self._static_pubs = {}
        for arm in ARMS:
            self.create_subscription(TareState, f"{arm}_arm/tare_state",
                                     lambda msg, arm=arm: self._on_tare_state(arm, msg), TARE_QOS)
            self.create_subscription(JointState, f"{arm}_arm/breakaway_load",
                                     lambda msg, arm=arm: self._on_breakaway_load(arm, msg),
                                     TARE_QOS)
            self._static_pubs[arm] = self.create_publisher(
                WrenchStamped, f"{arm}_arm/wrench_static", TARE_QOS)
        observer = " + momentum observer" if self._need_velocity else ""
        self.get_logger().info(
            f"force estimator up: method {p['method']}{observer}, damping {p['damping_m']:g} m, "
            f"dead-band {p['dead_band_n']:g} N, filter {p['filter_cutoff_hz']:g} Hz, "
            f"max input age {1000 * p['max_input_age_s']:g} ms ({p['age_reference']}); "
            f"wrenches in {frame}")

    # -- parameters ------------------------------------------------------------------------
    def _declare_parameters(self) -> dict:
        declare = functools.partial(declare_described, self, read_only=True)

        p = {
            "method": declare("method", "project",
                              "project: calibrated gains, model gravity, damped pinv; "
                              "baseline: the thesis's eq. 2.2 + plain pinv, tare-relative"),
            "use_momentum_observer": declare(
                "use_momentum_observer", False,
                "project method: generalized-momentum observer instead of the static "
                "estimate (for moving arms)"),
            "observer_gain_per_s": declare("observer_gain_per_s", 50.0,
                                           "momentum observer bandwidth K [1/s]", 0.1, 1000.0),
            "damping_m": declare("damping_m", 0.02,
                                 "maximum damping lambda of the least-squares solution [m]",
                                 0.0, 1.0),
            "singular_threshold_m": declare(
                "singular_threshold_m", 0.04,
                "damping starts when the Jacobian's smallest singular value is below this [m]",
                1e-6, 1.0),
            "dead_band_n": declare("dead_band_n", 0.0,
                                   "force magnitudes below this read 0 [N]", 0.0, 100.0),
            "filter_cutoff_hz": declare("filter_cutoff_hz", 5.0,
                                        "first-order low-pass cutoff of *_filtered [Hz]",
                                        0.01, 1000.0),
            "contact_on_threshold_n": declare("contact_on_threshold_n", 3.0,
                                              "contact when |filtered force| reaches this [N]",
                                              0.01, 1000.0),
            "contact_off_threshold_n": declare(
                "contact_off_threshold_n", 1.5,
                "contact ends when |filtered force| falls below this [N] (hysteresis)",
                0.0, 1000.0),
            "contact_min_interval_s": declare("contact_min_interval_s", 0.5,
                                              "at most one contact event per arm this often [s]",
                                              0.0, 3600.0),
            "end_effector_radius_m": declare("end_effector_radius_m", 0.04,
                                             "rubber sphere radius for contact points [m]",
                                             0.0, 0.5),
            "max_input_age_s": declare("max_input_age_s", 0.05,
                                       "older inputs never produce a wrench [s]", 0.0, 10.0),
            "input_queue_depth": declare(
                "input_queue_depth", 25,
                "samples kept per input topic while the node is busy (best effort; 25 = "
                "max_input_age_s at 500 Hz): a short stall delays wrenches instead of "
                "losing them", 1, 1000),
            "age_reference": declare("age_reference", "inputs",
                                     "inputs: age vs the newest input and the pairing wait; "
                                     "clock: node clock - stamp (use_sim_time with the sim)"),
            "gains_file": declare("gains_file", "",
                                  "per-joint torque gains YAML (ubot5_driver calibration); "
                                  "empty = ubot5_driver's installed joint_torque_gains.yaml; "
                                  "missing = nominal gains"),
            "stats_period_s": declare("stats_period_s", 10.0,
                                      "log processing-time statistics this often (wall) [s]; "
                                      "0 = never", 0.0, 3600.0),
            "base_frame_id": declare("base_frame_id", "base_link",
                                     "frame of the wrenches and contact events (REP 105)"),
            "gravity_frame_id": declare(
                "gravity_frame_id", "base_stabilized",
                "frame of {arm}_arm/wrench_gravity: base_link's origin and yaw, z up against "
                "gravity (base_link without roll and pitch)"),
            "max_tilt_age_s": declare("max_tilt_age_s", 0.05,
                                      "no gravity-aligned wrench when the newest IMU tilt is "
                                      "further than this from the wrench's stamp [s]",
                                      0.001, 10.0),
            "executor": declare("executor", "events",
                                "events (rclpy's EventsExecutor: low latency) or single "
                                "(SingleThreadedExecutor)", read_only=True),
        }
        p.update(declare_imu_gravity_parameters(declare))
        p.update(declare_sliding_parameters(declare))
        if p["executor"] not in EXECUTORS:
            raise ParameterValueError(f"executor must be one of {EXECUTORS}")
        if p["method"] not in METHODS:
            raise ParameterValueError(f"method must be one of {METHODS}, not '{p['method']}'")
        if p["age_reference"] not in AGE_REFERENCES:
            raise ParameterValueError(f"age_reference must be one of {AGE_REFERENCES}")
        if p["contact_off_threshold_n"] > p["contact_on_threshold_n"]:
            raise ParameterValueError("contact_off_threshold_n must not exceed the on threshold")
        if not p["base_frame_id"] or not p["gravity_frame_id"]:
            raise ParameterValueError("base_frame_id and gravity_frame_id must not be empty")
        return p

    def _load_gains(self, path_text: str):
        configured = load_configured_gains(path_text)
        if configured.warning:
            self.get_logger().warning(configured.warning)
        if configured.gains is None:
            return None
        self.get_logger().info(f"joint torque gains from {configured.source} "
                               f"({len(configured.gains)} joints)")
        return gain_multipliers(configured.gains)

    # -- warnings --------------------------------------------------------------------------
    def _warn(self, key: str, text: str) -> None:
        admitted = self._throttle.admit(key, text)
        if admitted is not None:
            self.get_logger().warning(admitted)

    def _reject(self, key: str, text: str) -> None:
        self.rejected += 1
        self._failing = True
        self._warn(key, f"no wrench: {text}")

    # -- inputs ----------------------------------------------------------------------------
    def _on_joint_states(self, msg: JointState) -> None:
        self._latest_joint_state = msg
        self._on_input("joint_states", "motor_currents", msg)

    def _on_motor_currents(self, msg: JointState) -> None:
        self._on_input("motor_currents", "joint_states", msg)

    def _on_input(self, topic: str, other: str, msg: JointState) -> None:
        problem = _malformed(msg, "effort" if topic == "motor_currents" else "position")
        if problem:
            self._reject(f"malformed {topic}", f"malformed {topic}: {problem}")
            return
        key = _stamp_ns(msg.header.stamp)
        now = time.monotonic()
        if key > self._newest_ns:
            self._newest_ns = key
        partner = self._pending[other].pop(key, None)
        if partner is None:
            pending = self._pending[topic]
            pending[key] = (msg, now)
            if len(pending) > _PENDING_MAX:  # drop the oldest: its partner never came
                del pending[min(pending)]
                self.unpaired += 1
            return
        partner_msg, received = partner
        if topic == "joint_states":
            joints, currents = msg, partner_msg
        else:
            joints, currents = partner_msg, msg
        # stale?
        if self._use_clock:
            age_ns = self.get_clock().now().nanoseconds - key
        else:
            age_ns = max(int((now - received) * 1e9), self._newest_ns - key)
        if age_ns > self._max_age_ns:
            self._reject("stale", f"stale input ({age_ns / 1e6:.1f} ms old, max "
                                  f"{self._max_age_ns / 1e6:.0f} ms)")
            return
        t0 = time.perf_counter()
        self._process(joints, currents)
        if self._stats_period > 0.0:
            done = time.perf_counter()
            self._proc_times.append(done - t0)
            if now - self._stats_last >= self._stats_period:
                self._log_stats(now)

    def _log_stats(self, now: float) -> None:
        times = np.array(self._proc_times) * 1e3
        self._proc_times = []
        self._stats_last = now
        self.get_logger().info(
            f"stats: {times.size} pairs, processing (estimate + 4 publishes) p50 "
            f"{np.percentile(times, 50):.3f} ms, p99 {np.percentile(times, 99):.3f} ms, max "
            f"{times.max():.2f} ms; totals: {self.samples} wrenches, {self.rejected} rejected, "
            f"{self.unpaired} unpaired inputs")

    def _process(self, joints: JointState, currents: JointState) -> None:
        try:
            positions = np.frombuffer(joints.position, dtype=float) if len(
                joints.position) else np.zeros(0)
            efforts = np.frombuffer(currents.effort, dtype=float) if len(
                currents.effort) else np.zeros(0)
            velocities = None
            if self._need_velocity:
                velocities = np.frombuffer(joints.velocity, dtype=float) if len(
                    joints.velocity) else np.zeros(0)
            stamp_s = joints.header.stamp.sec + joints.header.stamp.nanosec * 1e-9
            est = self.estimator.update(stamp_s, joints.name, positions, efforts,
                                        current_names=currents.name,
                                        velocities_rad_s=velocities)
        except (ForceEstimatorError, TypeError, ValueError) as exc:
            self._reject("input", f"bad input: {exc}")
            return
        if self._failing:
            self._failing = False
            if self._throttle.admit("recovered") is not None:
                self.get_logger().info("good input again: publishing wrenches")
        self.samples += 1
        for arm in est.tared_now:
            self._tare_source[ARMS.index(arm)] = "self"
            self.get_logger().info(
                f"{arm} arm: no tare_state received, tared on the first good sample "
                f"(t = {stamp_s:.3f} s); a tare_state from the driver replaces it")
        stamp = joints.header.stamp
        force, filtered = est.force_n, est.force_filtered_n
        arms = [k for k in range(2) if est.valid[k]]
        for k in arms:  # the raw wrenches first: they are the latency-critical stream
            raw = self._wrench[k]
            raw.header.stamp = stamp
            f = raw.wrench.force
            f.x, f.y, f.z = force[k].tolist()
            self._pubs[k][0].publish(raw)
        for k in arms:
            filt = self._wrench_f[k]
            filt.header.stamp = stamp
            f = filt.wrench.force
            f.x, f.y, f.z = filtered[k].tolist()
            self._pubs[k][1].publish(filt)
            event = self.detector.update(ARMS[k], stamp_s, filtered[k],
                                         est.end_effector_base_m[k])
            if event is not None:
                self._publish_event(event, stamp)
        if arms:
            self._publish_gravity_aligned(arms, stamp, stamp_s, force)

    def _publish_gravity_aligned(self, arms, stamp, stamp_s: float, force) -> None:
        try:
            rotation = self.tilt_gate.rotation_for(stamp_s)
        except StaleTiltError as exc:
            self._warn("tilt", f"no gravity-aligned wrench: {exc}")
            return
        rotated = force @ rotation.T
        for k in arms:
            msg = self._wrench_g[k]
            msg.header.stamp = stamp
            f = msg.wrench.force
            f.x, f.y, f.z = rotated[k].tolist()
            self._gravity_pubs[k].publish(msg)

    def _on_imu(self, msg: Imu) -> None:
        try:
            update = self.imu.update(msg, self._latest_joint_state)
        except TiltEstimatorError as exc:
            stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self.tilt_gate.set_tilt(stamp_s, float("nan"), float("nan"))
            self._warn("imu", f"imu sample rejected: {exc}")
            return
        if update is None:
            return
        self.tilt_gate.set_tilt(update.stamp_s, update.roll_rad, update.pitch_rad)
        if self.imu.gravity_from_tilt and update.gravity_base_m_s2 is not None:
            self.estimator.set_gravity_base(update.gravity_base_m_s2)
            self.static_estimator.set_gravity_base(update.gravity_base_m_s2)

    def _publish_event(self, event, stamp) -> None:
        msg = ContactEvent()
        msg.header.stamp = stamp
        msg.header.frame_id = self._p["base_frame_id"]
        msg.arm = event.arm
        msg.source = event.source
        (msg.contact_point.x, msg.contact_point.y,
         msg.contact_point.z) = event.contact_point_m.tolist()
        (msg.contact_normal.x, msg.contact_normal.y,
         msg.contact_normal.z) = event.contact_normal.tolist()
        msg.force_n.x, msg.force_n.y, msg.force_n.z = event.force_n.tolist()
        msg.force_magnitude_n = event.force_magnitude_n
        msg.deflection_m = 0.0
        self._event_pub.publish(msg)
        self.get_logger().info(f"contact at the {event.arm} end-effector: "
                               f"{event.force_magnitude_n:.1f} N")

    def _on_tare_state(self, arm: str, msg: TareState) -> None:
        if not msg.joint_names:
            return  # never tared
        if msg.arm and msg.arm != arm:
            self._warn("tare", f"{arm}_arm/tare_state names arm '{msg.arm}': ignored")
            return
        stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        try:
            if len(msg.currents_a) == len(msg.joint_names):
                # our own conversion, so tare and samples use the same torque constants
                self.estimator.tare(arm, msg.joint_names, msg.positions_rad,
                                    currents_a=msg.currents_a, stamp_s=stamp_s)
            else:
                self.estimator.tare(arm, msg.joint_names, msg.positions_rad,
                                    torques_nm=msg.torques_nm, stamp_s=stamp_s)
        except ForceEstimatorError as exc:
            self._warn("tare", f"{arm}_arm/tare_state rejected: {exc}")
            return
        self._tare_source[ARMS.index(arm)] = "driver"
        self.static_estimator.clear_tare(arm)
        self.get_logger().info(f"{arm} arm tared from tare_state (t = {stamp_s:.3f} s, "
                               f"settled: {msg.settled})")


    def _on_breakaway_load(self, arm: str, msg: JointState) -> None:
        """Friction-free load torques from the driver's stiction routine: the first after a
        tare becomes the static reference, each later one a static wrench."""
        joints = self._latest_joint_state
        if joints is None or _malformed(msg, "effort") or len(msg.position) != len(msg.name):
            self._warn("static", f"{arm}_arm/breakaway_load unusable (no joint_states yet or "
                                 "malformed): ignored")
            return
        names = list(joints.name)
        positions = np.array(joints.position, dtype=float)
        torques = np.zeros(len(names))
        index = {n: i for i, n in enumerate(names)}
        try:
            for name, q, tau in zip(msg.name, msg.position, msg.effort):
                positions[index[name]] = q
                torques[index[name]] = tau
        except KeyError as exc:
            self._warn("static", f"{arm}_arm/breakaway_load names unknown joint {exc}")
            return
        stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        try:
            if not self.static_estimator.is_tared(arm):
                self.static_estimator.tare(arm, names, positions, torques_nm=torques,
                                           stamp_s=stamp_s)
                self.get_logger().info(f"{arm} arm: static reference from breakaway loads")
                return
            estimate = self.static_estimator.update(stamp_s, names, positions,
                                                    torques_nm=torques)
        except ForceEstimatorError as exc:
            self._warn("static", f"{arm}_arm/breakaway_load rejected: {exc}")
            return
        out = WrenchStamped()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = self._p["base_frame_id"]
        f = estimate.force_n[ARMS.index(arm)]
        out.wrench.force.x, out.wrench.force.y, out.wrench.force.z = f.tolist()
        self._static_pubs[arm].publish(out)
        self.get_logger().info(f"{arm} arm static wrench ({f[0]:+.2f}, {f[1]:+.2f}, "
                               f"{f[2]:+.2f}) N")


def main(args=None) -> None:
    run_node("force_estimator_node", ForceEstimatorNode,
             make_executor=lambda node: sensor_stream_executor(
                 node.get_parameter("executor").value),
             startup_errors=(ParameterValueError, ParameterRangeError, GainsFileError),
             before_spin=freeze_startup_objects, args=args)


if __name__ == "__main__":
    main()
