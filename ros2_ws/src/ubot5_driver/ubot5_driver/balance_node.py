"""ROS 2 node around `BalanceController`: keeps the uBot-5 upright on its wheels, tracking cmd_vel.

Topics (relative names, so namespaces and remapping work):
  in   imu                  sensor_msgs/Imu (sensor QoS): chassis accelerometer and gyroscope,
                            axes of base_link
  in   joint_states         sensor_msgs/JointState (sensor QoS): wheel encoders and the arm
                            posture (which sets the pendulum model and the LQR gains)
       an IMU sample and the joint states with the identical stamp run one control period
       (whichever arrives second completes the pair); the period's length is the stamp
       difference to the previous pair (lost samples lengthen it)
  in   cmd_vel              geometry_msgs/Twist (reliable): linear.x [m/s], angular.z [rad/s]
  out  joint_current_commands  sensor_msgs/JointState (reliable): the wheels' motor currents
                            [A] in `effort`, straight to the motors (`current_topic`): a
                            500 Hz balance loop cannot afford the current gateway's extra
                            hop, and thermally clipping a balancing robot's wheels would drop
                            it; the controller limits the currents itself
  out  balance/state        ubot5_interfaces/BalanceState (reliable), `state_rate_hz`; with
                            the external load the controller observes on the body
                            (`load_force_n`, `load_moment_nm`) and the payload in the
                            model (`payload_mass_kg`)
Services:
  balance/reset            std_srvs/Trigger: re-arm after a fall (put the robot upright first)
  balance/set_payload      ubot5_interfaces/SetPayload: an object the robot holds (mass at a
                            point in base_link, ramped in over control time) becomes part of
                            the pendulum: equilibrium and gains include it; mass 0 drops it.
                            Refused beyond `max_payload_kg` / `max_payload_distance_m` /
                            `max_payload_ramp_s`, with NaN, or before the first sensor data

On a fall (pitch beyond `fall_pitch_rad` from the equilibrium) the node logs an error, keeps
commanding 0 A and reports state "fallen" until reset. Leaning on an obstacle (beyond
`leaning_pitch_rad` with the wheels at the current limit and the axle still for
`leaning_time_s`) is reported as state "leaning" with a throttled warning; the controller
keeps its wheels on (stopped, the robot would slide down what it leans on). Bad input (NaN,
missing wheels, stale joint states) gives a throttled warning and no command for that period;
the simulator's and robot's servos fall back to holding when commands stop.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger
from ubot5_description.actuators import load_actuator_table
from ubot5_interfaces.msg import BalanceState
from ubot5_interfaces.srv import SetPayload
from ubot5_node_support.log_throttle import KeyedThrottle
from ubot5_node_support.node_main import run_node
from ubot5_node_support.parameters import ParameterRangeError, declare_described

from ubot5_driver.balance_controller import (
    BalanceConfig,
    BalanceController,
    BalanceControllerError,
    WheelState,
)
from ubot5_driver.balance_model import WHEEL_JOINTS, BalanceModel, BalanceModelError
from ubot5_driver.payload_ramp import PayloadLimits, PayloadRamp, PayloadRampError

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)

CONFIG_DESCRIPTIONS = {
    "rate_hz": "control rate = the IMU rate [Hz]",
    "position_tolerance_m": "LQR: acceptable distance from the moving reference [m]",
    "pitch_tolerance_rad": "LQR: acceptable pitch error [rad]",
    "speed_tolerance_m_s": "LQR: acceptable speed error [m/s]",
    "pitch_rate_tolerance_rad_s": "LQR: acceptable pitch rate [rad/s]",
    "torque_tolerance_nm": "LQR: acceptable total wheel torque [N m]",
    "position_integral_tolerance_m_s": "LQR: acceptable integral of the position error [m s]",
    "max_integral_lean_rad": "the position integral may lean the robot this far [rad]",
    "max_load_lean_rad": "bound of the sensed-load feed-forward lean (in-process) [rad]",
    "yaw_tolerance_rad": "LQR: acceptable yaw error [rad]",
    "yaw_rate_tolerance_rad_s": "LQR: acceptable turn-rate error [rad/s]",
    "yaw_torque_tolerance_nm": "LQR: acceptable differential wheel torque [N m]",
    "max_speed_m_s": "cmd_vel linear speed limit [m/s]",
    "max_turn_rate_rad_s": "cmd_vel turn-rate limit [rad/s]",
    "max_acceleration_m_s2": "speed reference ramp [m/s^2]",
    "max_jerk_m_s3": "the ramp's acceleration changes at most this fast [m/s^3]",
    "speed_approach_gain_1_s": "acceleration = this x the speed still to go [1/s]",
    "max_angular_acceleration_rad_s2": "turn-rate reference ramp [rad/s^2]",
    "max_position_error_m": "the reference is dragged along beyond this distance [m]",
    "max_yaw_error_rad": "the yaw reference is dragged along beyond this [rad]",
    "command_timeout_s": "no cmd_vel for this long (control time): stop [s]",
    "max_wheel_current_a": "wheel motor current limit [A]",
    "blend_velocity_rad_s": "driving/back-driven motor model blend band [rad/s]",
    "fall_pitch_rad": "a fall: pitch this far from the equilibrium [rad] ...",
    "fall_time_s": "... for this long [s]",
    "leaning_pitch_rad": "leaning on an obstacle (reported): this far from the "
                         "equilibrium [rad] ...",
    "leaning_speed_m_s": "... the axle slower than this, the wheels at the current limit "
                         "[m/s] ...",
    "leaning_time_s": "... for this long [s]",
    "estimator_correction_gain_1_s": "pitch filter: accelerometer correction gain [1/s]",
    "estimator_bias_gain_1_s2": "pitch filter: gyro bias learning gain [1/s^2]",
    "posture_tolerance_rad": "re-derive the model and gains when a joint moved this far [rad]",
    "payload_mass_tolerance_kg": "re-derive them when a held payload's mass changed this much "
                                 "[kg] (balance/set_payload)",
    "payload_position_tolerance_m": "re-derive them when a held payload moved this far [m]",
    "load_observer_gain_1_s": "bandwidth of the external-load observer (balance/state "
                              "load_force_n, load_moment_nm) [1/s]",
}


_PENDING_MAX = 16
_RESTART_NS = 500_000_000  # stamps this far back: the sensors' clock restarted


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class BalanceNode(Node):
    def __init__(self):
        super().__init__("balance_node")
        self._throttle = KeyedThrottle(interval_s=2.0)
        p = self._declare_parameters()
        self._p = p
        table = load_actuator_table().subset(WHEEL_JOINTS)
        self.controller = BalanceController(BalanceModel(), table.torque_per_amp_nm,
                                            table.gearhead_efficiency, p["config"])
        self._pending_imu: dict[int, Imu] = {}
        self._pending_joints: dict[int, JointState] = {}
        self._last_pair_ns: int | None = None
        self._wheel_index: list[int] | None = None
        self._names: tuple[str, ...] = ()
        self._periods = 0
        self._falls = 0
        self._last_posture_s = -np.inf
        self._last_output = None
        self._current_msg = JointState(name=list(WHEEL_JOINTS))
        self._payload = PayloadRamp(p["payload_limits"])
        self._payload_applied: tuple[float, tuple] | None = None

        self._current_pub = self.create_publisher(JointState, p["current_topic"], COMMAND_QOS)
        self._state_pub = self.create_publisher(BalanceState, "balance/state", COMMAND_QOS)
        self.create_subscription(JointState, "joint_states", self._on_joint_states,
                                 qos_profile_sensor_data)
        self.create_subscription(Imu, "imu", self._on_imu, qos_profile_sensor_data)
        self.create_subscription(Twist, "cmd_vel", self._on_cmd_vel, COMMAND_QOS)
        self.create_service(Trigger, "balance/reset", self._on_reset)
        self.create_service(SetPayload, "balance/set_payload", self._on_set_payload)
        gains = self.controller.gains
        self.get_logger().info(
            f"balance controller up: {p['config'].rate_hz:.0f} Hz, currents on "
            f"'{p['current_topic']}'; zero posture: equilibrium pitch "
            f"{np.degrees(gains.params.equilibrium_pitch_rad):.2f} deg, K = "
            f"{np.array2string(gains.pitch_gain, precision=2)}")

    def _declare_parameters(self) -> dict:
        declare = functools.partial(declare_described, self)
        defaults = BalanceConfig()
        values = {}
        for f in dataclasses.fields(BalanceConfig):
            values[f.name] = float(declare(f.name, float(getattr(defaults, f.name)),
                                           CONFIG_DESCRIPTIONS[f.name], 1e-6, 1e6))
        return {
            "config": BalanceConfig(**values),
            "current_topic": declare("current_topic", "joint_current_commands",
                                     "where the wheel currents go (the motors, or the motor "
                                     "interface's current gateway joint_current_requests)"),
            "posture_rate_hz": declare("posture_rate_hz", 20.0,
                                       "how often the arm posture updates the model [Hz]",
                                       0.1, 1000.0),
            "state_rate_hz": declare("state_rate_hz", 50.0, "balance/state rate [Hz]",
                                     0.1, 1000.0),
            "payload_limits": PayloadLimits(
                declare("max_payload_kg", PayloadLimits().max_mass_kg,
                        "balance/set_payload: heaviest payload accepted [kg]", 0.0, 100.0),
                declare("max_payload_distance_m", PayloadLimits().max_distance_m,
                        "balance/set_payload: farthest payload point from the axle [m]",
                        0.0, 10.0),
                declare("max_payload_ramp_s", PayloadLimits().max_ramp_s,
                        "balance/set_payload: longest ramp [s]", 0.0, 600.0)),
        }

    def _warn(self, text: str) -> None:
        admitted = self._throttle.admit(text)
        if admitted is not None:
            self.get_logger().warning(admitted)

    # Inputs --------------------------------------------------------------------------------
    def _on_joint_states(self, msg: JointState) -> None:
        names = tuple(msg.name)
        if names != self._names:
            self._names = names
            try:
                self._wheel_index = [names.index(n) for n in WHEEL_JOINTS]
            except ValueError:
                self._wheel_index = None
        if self._wheel_index is None:
            self._warn(f"joint_states without {' / '.join(WHEEL_JOINTS)}: ignored")
            return
        if len(msg.position) != len(names) or len(msg.velocity) != len(names):
            self._warn("joint_states: positions/velocities do not match the names: ignored")
            return
        self._pair(_stamp_ns(msg.header.stamp), joints=msg)

    def _pair(self, stamp_ns: int, imu: Imu | None = None,
              joints: JointState | None = None) -> None:
        """Store one half of a sample; run the control period when both halves are in."""
        if imu is not None:
            other = self._pending_joints.pop(stamp_ns, None)
            if other is None:
                self._pending_imu[stamp_ns] = imu
            else:
                imu, joints = imu, other
        else:
            other = self._pending_imu.pop(stamp_ns, None)
            if other is None:
                self._pending_joints[stamp_ns] = joints
            else:
                imu = other
        if imu is None or joints is None:
            for pending in (self._pending_imu, self._pending_joints):
                while len(pending) > _PENDING_MAX:
                    pending.pop(min(pending))
            return
        for pending in (self._pending_imu, self._pending_joints):  # older halves are lost
            for stale in [k for k in pending if k < stamp_ns]:
                del pending[stale]
        if self._last_pair_ns is not None and stamp_ns < self._last_pair_ns - _RESTART_NS:
            self.get_logger().info("sensor time jumped back (simulator reset?): controller reset")
            self.controller.reset()
            self._last_pair_ns = None
        elif self._last_pair_ns is not None and stamp_ns <= self._last_pair_ns:
            return  # out of order: a newer sample already ran
        elapsed_s = None if self._last_pair_ns is None else (stamp_ns - self._last_pair_ns) * 1e-9
        self._last_pair_ns = stamp_ns
        self._control(imu, joints, elapsed_s)

    def _on_imu(self, msg: Imu) -> None:
        self._pair(_stamp_ns(msg.header.stamp), imu=msg)

    def _on_cmd_vel(self, msg: Twist) -> None:
        try:
            self.controller.command_twist(msg.linear.x, msg.angular.z)
        except BalanceControllerError as exc:
            self._warn(f"cmd_vel rejected: {exc}")

    def _update_posture(self, msg: JointState, now_s: float) -> None:
        if now_s - self._last_posture_s < 1.0 / self._p["posture_rate_hz"]:
            return
        self._last_posture_s = now_s
        posture = {n: q for n, q in zip(msg.name, msg.position) if n not in WHEEL_JOINTS}
        try:
            self.controller.set_posture(posture)
        except (BalanceModelError, ValueError) as exc:
            self._warn(f"posture not used: {exc}")

    def _update_payload(self, now_s: float) -> None:
        mass = self._payload.mass_at(now_s)
        wanted = (mass, tuple(self._payload.position_base_m))
        if wanted == self._payload_applied:
            return
        try:
            self.controller.set_payload(*wanted)
        except (BalanceControllerError, BalanceModelError, ValueError) as exc:
            self._warn(f"payload not used: {exc}")
        self._payload_applied = wanted

    def _on_set_payload(self, request, response):
        now_s = math.nan if self._last_pair_ns is None else self._last_pair_ns * 1e-9
        p = request.position_m
        try:
            self._payload.request(now_s, request.mass_kg, (p.x, p.y, p.z), request.ramp_s)
        except PayloadRampError as exc:
            response.success, response.message = False, f"payload refused: {exc}"
            self.get_logger().warning(response.message)
            return response
        response.success = True
        response.message = (f"payload {request.mass_kg:.2f} kg at ({p.x:.2f}, {p.y:.2f}, "
                            f"{p.z:.2f}) m in base_link, over {request.ramp_s:.1f} s")
        self.get_logger().info(response.message)
        return response

    # The control period ----------------------------------------------------------------------
    def _control(self, msg: Imu, joints: JointState, elapsed_s: float | None) -> None:
        now_s = _stamp_s(msg.header.stamp)
        period_s = 1.0 / self._p["config"].rate_hz
        if elapsed_s is not None and elapsed_s > 10 * period_s:
            self._warn(f"{elapsed_s * 1000:.0f} ms without a sample pair (counted as "
                       f"{10 * period_s * 1000:.0f} ms)")
            elapsed_s = 10 * period_s
        elif elapsed_s is not None and elapsed_s < 0.2 * period_s:
            elapsed_s = 0.2 * period_s
        self._update_posture(joints, now_s)
        self._update_payload(now_s)
        w = self._wheel_index
        gyro = (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z)
        accel = (msg.linear_acceleration.x, msg.linear_acceleration.y,
                 msg.linear_acceleration.z)
        wheels = WheelState((joints.position[w[0]], joints.position[w[1]]),
                            (joints.velocity[w[0]], joints.velocity[w[1]]))
        was_fallen = self.controller.fallen
        try:
            out = self.controller.step(gyro, accel, wheels, elapsed_s)
        except (BalanceControllerError, ValueError) as exc:
            self._warn(f"control period skipped: {exc}")
            return
        if out.fallen and not was_fallen:
            self._falls += 1
            self.get_logger().error(
                f"fall detected: pitch {np.degrees(out.pitch_rad):.1f} deg (equilibrium "
                f"{np.degrees(out.equilibrium_pitch_rad):.1f}); wheel motors stopped until "
                "balance/reset")
        if out.leaning:
            self._warn("leaning on an obstacle: wheels at the current limit and the axle still "
                       "(see balance/state for the pitch); put the robot upright")
        self._current_msg.header.stamp = msg.header.stamp
        self._current_msg.effort = out.currents_a.tolist()
        self._current_pub.publish(self._current_msg)
        self._last_output = out
        self._periods += 1
        every = max(1, round(self._p["config"].rate_hz / self._p["state_rate_hz"]))
        if self._periods % every == 0:
            self._publish_state(msg.header.stamp, out)

    def _publish_state(self, stamp, out) -> None:
        state = BalanceState()
        state.header.stamp = stamp
        state.header.frame_id = "base_link"
        state.state = "fallen" if out.fallen else "leaning" if out.leaning else "balancing"
        state.pitch_rad = out.pitch_rad
        state.pitch_rate_rad_s = out.pitch_rate_rad_s
        state.equilibrium_pitch_rad = out.equilibrium_pitch_rad
        state.gyro_bias_rad_s = out.gyro_bias_rad_s
        state.speed_m_s = out.speed_m_s
        state.turn_rate_rad_s = out.turn_rate_rad_s
        state.speed_ref_m_s = out.speed_ref_m_s
        state.turn_rate_ref_rad_s = out.turn_rate_ref_rad_s
        state.position_error_m = out.position_error_m
        state.wheel_currents_a = [float(v) for v in out.currents_a]
        state.saturated = out.saturated
        state.falls = self._falls
        state.load_force_n = out.load_force_n
        state.load_moment_nm = out.load_moment_nm
        payload = self.controller.payload
        state.payload_mass_kg = 0.0 if payload is None else payload.mass_kg
        self._state_pub.publish(state)

    def _on_reset(self, request, response):
        was_fallen = self.controller.fallen
        self.controller.reset()
        response.success = True
        response.message = ("re-armed after a fall" if was_fallen else "balance controller reset")
        self.get_logger().info(response.message)
        return response


def main(args=None) -> None:
    run_node("balance_node", BalanceNode,
             startup_errors=(ParameterRangeError, BalanceControllerError, BalanceModelError),
             args=args)


if __name__ == "__main__":
    main()
