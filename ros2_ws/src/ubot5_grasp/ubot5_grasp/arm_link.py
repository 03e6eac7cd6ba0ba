"""One arm's compliance controller seen over ROS: its state in, the grasp machine's orders out.

Subscribes `{arm}_arm/compliance_state` (ubot5_interfaces/ComplianceState) and, for the force
normal, `{arm}_arm/wrench_filtered` (geometry_msgs/WrenchStamped: the force of the
environment on the end-effector, force_estimator_node). Publishes `{arm}_arm/equilibrium_target`
and `{arm}_arm/endpoint_target` (geometry_msgs/PointStamped, base frame); calls
`{arm}_arm/set_control_mode` (SetControlMode), `{arm}_arm/tare` (std_srvs/Trigger, the motor
interface) and the action `{arm}_arm/apply_force_profile` (ApplyForceProfile).

Service and action calls are asynchronous; a refused or failed call is reported through
`failures` (read and cleared by the node), which aborts the grasp; a push the controller cut
short (its watchdog held the arm) only through `notes` (a warning).
"""

from __future__ import annotations

import threading
import time

import numpy as np
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PointStamped, Vector3, WrenchStamped
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_srvs.srv import Trigger
from ubot5_interfaces.action import ApplyForceProfile
from ubot5_interfaces.msg import ComplianceState
from ubot5_interfaces.srv import SetControlMode

from ubot5_grasp.grasp_machine import ArmOrder, ArmSense

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def _xyz(msg) -> np.ndarray:
    return np.array([msg.x, msg.y, msg.z], dtype=float)


def stamp_s(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


class ArmLink:
    """The grasp node's connection to one arm ("left" or "right")."""

    def __init__(self, node, arm: str, base_frame_id: str, use_force: bool, callback_group,
                 companion):
        """companion: the node's `CompanionNode`, which takes the two high-rate inputs
        (compliance state and wrench, 500 Hz each) in a thread of its own; the clients stay
        on `node` in `callback_group`."""
        self.node = node
        self.arm = arm
        self.base_frame_id = base_frame_id
        prefix = f"{arm}_arm"
        self._lock = threading.Lock()
        self._state: ComplianceState | None = None
        self._state_wall = -np.inf
        self._force: np.ndarray | None = None
        self._force_wall = -np.inf
        self.failures: list[str] = []  # abort the grasp
        self.notes: list[str] = []  # only worth a warning
        self._profile_goal = None  # ClientGoalHandle of the running push
        self._last_target: dict[str, np.ndarray] = {}
        companion.subscribe(ComplianceState, f"{prefix}/compliance_state", self._on_state,
                            qos_profile_sensor_data)
        if use_force:
            companion.subscribe(WrenchStamped, f"{prefix}/wrench_filtered", self._on_wrench,
                                qos_profile_sensor_data)
        self._eq_pub = node.create_publisher(PointStamped, f"{prefix}/equilibrium_target",
                                             COMMAND_QOS)
        self._ep_pub = node.create_publisher(PointStamped, f"{prefix}/endpoint_target",
                                             COMMAND_QOS)
        self._mode_client = node.create_client(SetControlMode, f"{prefix}/set_control_mode",
                                               callback_group=callback_group)
        self._tare_client = node.create_client(Trigger, f"{prefix}/tare",
                                               callback_group=callback_group)
        self._profile_client = ActionClient(node, ApplyForceProfile,
                                            f"{prefix}/apply_force_profile",
                                            callback_group=callback_group)

    # -- inputs ------------------------------------------------------------------------------
    def _on_state(self, msg: ComplianceState) -> None:
        with self._lock:
            self._state = msg
            self._state_wall = time.monotonic()

    def _on_wrench(self, msg: WrenchStamped) -> None:
        f = msg.wrench.force
        force = np.array([f.x, f.y, f.z], dtype=float)
        if not np.isfinite(force).all():
            return
        with self._lock:
            self._force = force
            self._force_wall = time.monotonic()

    def state_age_s(self) -> float:
        with self._lock:
            return time.monotonic() - self._state_wall

    def sense(self, max_force_age_s: float) -> tuple[float, ArmSense] | None:
        """(sensor stamp [s], ArmSense) from the latest compliance state; None before any."""
        with self._lock:
            msg = self._state
            force = (self._force.copy() if self._force is not None
                     and time.monotonic() - self._force_wall <= max_force_age_s else None)
        if msg is None:
            return None
        sense = ArmSense(mode=msg.mode, endpoint_m=_xyz(msg.endpoint_position),
                         equilibrium_m=_xyz(msg.equilibrium_point),
                         spring_force_n=_xyz(msg.spring_force_n),
                         profile_active=bool(msg.profile_active),
                         inputs_fresh=bool(msg.inputs_fresh), force_n=force)
        return stamp_s(msg.header), sense

    def services_ready(self) -> list[str]:
        """Names of the interfaces that are missing (empty: all there)."""
        missing = []
        if not self._mode_client.service_is_ready():
            missing.append(self._mode_client.srv_name)
        if not self._profile_client.server_is_ready():
            missing.append(f"{self.arm}_arm/apply_force_profile")
        return missing

    # -- orders ------------------------------------------------------------------------------
    def _point(self, p: np.ndarray) -> PointStamped:
        msg = PointStamped()
        msg.header.frame_id = self.base_frame_id
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in p)
        return msg

    def _publish_target(self, kind: str, publisher, target) -> None:
        target = np.asarray(target, dtype=float)
        last = self._last_target.get(kind)
        if last is not None and np.array_equal(last, target):
            return  # unchanged: the controller keeps heading there
        self._last_target[kind] = target.copy()
        publisher.publish(self._point(target))

    def carry_out(self, order: ArmOrder) -> None:
        if order.tare and self._tare_client.service_is_ready():
            self._tare_client.call_async(Trigger.Request())
        if order.mode is not None:
            self._last_target.clear()
            future = self._mode_client.call_async(SetControlMode.Request(mode=order.mode))
            future.add_done_callback(lambda f, m=order.mode: self._mode_done(f, m))
        if order.cancel_push:
            self.cancel_push()
        if order.endpoint_target_m is not None:
            self._publish_target("endpoint", self._ep_pub, order.endpoint_target_m)
        if order.equilibrium_target_m is not None:
            self._publish_target("equilibrium", self._eq_pub, order.equilibrium_target_m)
        if order.push is not None:
            p = order.push
            goal = ApplyForceProfile.Goal(
                direction=Vector3(x=float(p.direction[0]), y=float(p.direction[1]),
                                  z=float(p.direction[2])),
                magnitude_n=float(p.magnitude_n), ramp_s=float(p.ramp_s),
                hold_s=float(p.hold_s))
            future = self._profile_client.send_goal_async(goal)
            future.add_done_callback(self._push_accepted)

    def cancel_push(self) -> None:
        with self._lock:
            handle, self._profile_goal = self._profile_goal, None
        if handle is not None:
            handle.cancel_goal_async()

    def _fail(self, text: str) -> None:
        with self._lock:
            self.failures.append(f"{self.arm} arm: {text}")

    def take_failures(self) -> list[str]:
        with self._lock:
            failures, self.failures = self.failures, []
        return failures

    def take_notes(self) -> list[str]:
        with self._lock:
            notes, self.notes = self.notes, []
        return notes

    def _mode_done(self, future, mode: str) -> None:
        try:
            response = future.result()
        except Exception as exc:  # the service went away
            self._fail(f"set_control_mode {mode} failed: {exc}")
            return
        if not response.success:
            self._fail(f"set_control_mode {mode} refused: {response.message}")

    def _push_accepted(self, future) -> None:
        try:
            handle = future.result()
        except Exception as exc:
            self._fail(f"apply_force_profile failed: {exc}")
            return
        if not handle.accepted:
            self._fail("apply_force_profile goal rejected")
            return
        with self._lock:
            self._profile_goal = handle
        handle.get_result_async().add_done_callback(lambda f, h=handle: self._push_done(f, h))

    def _push_done(self, future, handle) -> None:
        with self._lock:
            if self._profile_goal is handle:
                self._profile_goal = None
        try:
            result = future.result()
        except Exception as exc:
            self._fail(f"apply_force_profile failed: {exc}")
            return
        # A push cancelled by the grasp is no failure; one the controller aborted (its
        # watchdog held the arm) leaves that push short, which the probe survives.
        if result.status == GoalStatus.STATUS_ABORTED:
            with self._lock:
                self.notes.append(f"{self.arm} arm: push cut short: {result.result.message}")
