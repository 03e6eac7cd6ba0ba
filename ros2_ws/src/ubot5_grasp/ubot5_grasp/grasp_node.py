"""The `grasp` action server (ubot5_interfaces/Grasp): bimanual grasping by probing.

A thin node around `grasp_machine.GraspMachine`: a timer at `control_rate_hz` steps the
machine with both arms' compliance states (time = their sensor stamps) and carries out its
orders through `arm_link.ArmLink`; the action's execute callback waits for the outcome,
publishing one feedback row per probe (Table 6.1) and one per phase change.

Goals. One grasp at a time. A goal that arrives while one runs is rejected
(`second_goal_policy: reject`, the default) or preempts it (`preempt`: the running goal is
aborted with reason "preempted" once its object is set down and the arms are clear, then the
new one starts). After a successful grasp the object stays held; `grasp/release`
(std_srvs/Trigger) sets it down and lets go, and so does the next goal before it starts.
Cancel: the object is set down if lifted, the squeeze relaxed and the arms left compliant;
the result then has reason "cancelled".

A balancing robot: a goal with `object_mass_kg` > 0 has that mass sent to the balance
controller (`payload_service`, ubot5_interfaces/SetPayload, default `balance/set_payload`) at
the hands from the lift on, ramped in over `payload_ramp_s`, and taken back when the grasp
stops holding (`payload_handoff.PayloadHandoff`). Without the service (a robot in its stand)
the grasp runs as it would and the node warns once.

The compliance states and wrenches (500 Hz per arm) come in on a hidden companion node,
`_grasp_node_companion` (ubot5_node_support.companion_node), in a thread of its own; the
action, the service, the clients and the timer stay on this node's multi-threaded executor.

The node never reads the simulator's truth; it sees the compliance controller's state and
the force estimator's wrench only.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from dataclasses import fields

import numpy as np
import rclpy
from geometry_msgs.msg import Point, Vector3
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from std_srvs.srv import Trigger
from ubot5_interfaces.action import Grasp
from ubot5_interfaces.srv import SetPayload
from ubot5_node_support.companion_node import CompanionNode
from ubot5_node_support.log_throttle import KeyedThrottle
from ubot5_node_support.node_main import run_node
from ubot5_node_support.parameters import declare_described

from ubot5_grasp.arm_link import ArmLink
from ubot5_grasp.goal_admission import GoalAdmission
from ubot5_grasp.grasp_machine import (
    ARMS,
    REASON_CANCELLED,
    REASON_LIMITS,
    REASON_PREEMPTED,
    GraspError,
    GraspGoal,
    GraspMachine,
)
from ubot5_grasp.grasp_settings import DESCRIPTIONS, GraspSettings, GraspSettingsError
from ubot5_grasp.payload_handoff import PayloadHandoff, PayloadHandoffError, PayloadRequest

POLL_S = 0.02


def _point(p) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _vector(v) -> Vector3:
    if v is None:
        return Vector3()
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


class GraspNode(Node):
    def __init__(self):
        super().__init__("grasp")
        self._throttle = KeyedThrottle(2.0)
        p, settings = self._declare_parameters()
        self._p = p
        self._goals = GoalAdmission(p["second_goal_policy"])  # under self._lock; checks it
        self.machine = GraspMachine(settings)
        self._payload = PayloadHandoff(p["payload_ramp_s"], p["payload_move_threshold_m"])
        self._lock = threading.Lock()
        self._group = ReentrantCallbackGroup()
        timer_group = MutuallyExclusiveCallbackGroup()
        self._companion = CompanionNode(self)
        self._links = {arm: ArmLink(self, arm, p["base_frame_id"], p["use_force_normals"],
                                    self._group, self._companion) for arm in ARMS}
        self._records: list = []  # feedback rows not yet published: (record, phase)
        self._phase_events: list[str] = []
        self._outcome = None
        self._t_s = None
        ActionServer(self, Grasp, "grasp", execute_callback=self._execute,
                     goal_callback=self._on_goal, cancel_callback=self._on_cancel,
                     handle_accepted_callback=self._on_accepted,
                     callback_group=self._group)
        self.create_service(Trigger, "grasp/release", self._on_release,
                            callback_group=self._group)
        self._payload_client = (self.create_client(SetPayload, p["payload_service"],
                                                   callback_group=self._group)
                                if p["payload_service"] else None)
        self.create_timer(1.0 / p["control_rate_hz"], self._on_timer, callback_group=timer_group)
        self._companion.start()
        self.get_logger().info(
            f"grasp server up: action 'grasp', {p['control_rate_hz']:g} Hz, second goals "
            f"{p['second_goal_policy']}, normals from {settings.normal_source}")

    def destroy_node(self):
        self._companion.stop()
        return super().destroy_node()

    # -- parameters --------------------------------------------------------------------------
    def _declare_parameters(self) -> tuple[dict, GraspSettings]:
        declare = functools.partial(declare_described, self)
        p = {
            "control_rate_hz": declare("control_rate_hz", 50.0,
                                       "rate the grasp machine is stepped at [Hz]", 5.0, 500.0),
            "base_frame_id": declare("base_frame_id", "base_link",
                                     "frame of all targets and goal positions (REP 105)"),
            "second_goal_policy": declare("second_goal_policy", "reject",
                                          "a goal while one runs: reject or preempt"),
            "use_force_normals": declare("use_force_normals", True,
                                         "subscribe {arm}_arm/wrench_filtered for the force "
                                         "normal"),
            "max_input_age_s": declare("max_input_age_s", 0.5,
                                       "compliance states older than this (wall time) pause "
                                       "the grasp [s]", 0.01, 10.0),
            "payload_service": declare("payload_service", "balance/set_payload",
                                       "SetPayload service of the balance controller that "
                                       "takes a goal's object_mass_kg from the lift on (empty: "
                                       "never called)"),
            "payload_ramp_s": declare("payload_ramp_s", 1.0,
                                      "the held mass ramps into the balance model over this "
                                      "from the lift's start [s]", 0.0, 10.0),
            "payload_move_threshold_m": declare("payload_move_threshold_m", 0.02,
                                                "the hands moved this far re-send the held "
                                                "mass's point [m]", 0.001, 0.5),
        }
        defaults = GraspSettings()
        values = {}
        for f in fields(GraspSettings):
            text, low, high = DESCRIPTIONS[f.name]
            default = getattr(defaults, f.name)
            if isinstance(default, tuple):
                values[f.name] = tuple(declare(f.name, [float(v) for v in default], text))
            elif isinstance(default, float):
                values[f.name] = declare(f.name, default, text, float(low), float(high))
            else:
                values[f.name] = declare(f.name, default, text)
                if isinstance(default, int) and not low <= values[f.name] <= high:
                    raise GraspSettingsError(f"{f.name} = {values[f.name]} outside "
                                             f"[{low}, {high}]")
        return p, GraspSettings(**values)

    def _warn(self, text: str) -> None:
        admitted = self._throttle.admit(text)
        if admitted is not None:
            self.get_logger().warning(admitted)

    # -- the control loop --------------------------------------------------------------------
    def _on_timer(self) -> None:
        senses, stamps = {}, []
        for arm, link in self._links.items():
            got = link.sense(self._p["max_input_age_s"])
            age = link.state_age_s()
            if got is None or age > self._p["max_input_age_s"]:
                if self.machine.busy:
                    self._warn(f"{arm}_arm/compliance_state "
                               f"{'missing' if got is None else f'{age:.1f} s old'}: "
                               "the grasp waits")
                return
            stamps.append(got[0])
            senses[arm] = got[1]
        t_s = min(stamps)
        with self._lock:
            for link in self._links.values():
                for note in link.take_notes():
                    self._warn(note)
                for failure in link.take_failures():
                    self._warn(failure)
                    self.machine.cancel(REASON_LIMITS, failure)
            try:
                out = self.machine.step(t_s, senses)
            except GraspError as exc:
                self._warn(f"grasp step rejected its input: {exc}")
                return
            self._t_s = t_s
            for arm, order in out.orders.items():
                self._links[arm].carry_out(order)
            try:
                due = self._payload.update(t_s, self.machine.phase,
                                           [senses[arm].endpoint_m for arm in ARMS])
            except PayloadHandoffError as exc:
                self._warn(f"held mass not sent to the balance model: {exc}")
                due = None
            if due is not None:
                self._send_payload(due)
            if out.record is not None:
                self._records.append((out.record, "probe"))
                self._log_probe(out.record)
            elif out.phase_changed and self.machine.records:
                self._records.append((self.machine.records[-1], self.machine.phase))
            if out.outcome is not None:
                self._outcome = out.outcome

    def _send_payload(self, due: PayloadRequest) -> None:
        if self._payload_client is None:
            return
        name = self._payload_client.srv_name
        if not self._payload_client.service_is_ready():
            if due.mass_kg > 0.0:
                self._warn(f"{name} not available: the held {due.mass_kg:g} kg is not in the "
                           "balance model (fine for a robot in its stand)")
            return
        p = due.position_base_m
        request = SetPayload.Request(mass_kg=float(due.mass_kg), ramp_s=float(due.ramp_s),
                                     position_m=_point(p))
        self.get_logger().info(f"{name}: {due.mass_kg:g} kg at ({p[0]:.3f}, {p[1]:.3f}, "
                               f"{p[2]:.3f}) m, ramp {due.ramp_s:.2f} s")
        self._payload_client.call_async(request).add_done_callback(
            functools.partial(self._on_payload_answer, name))

    def _on_payload_answer(self, name: str, future) -> None:
        answer = future.result() if future.exception() is None else None
        if answer is None or not answer.success:
            why = future.exception() if answer is None else answer.message
            self._warn(f"{name} refused the held mass: {why}")

    def _log_probe(self, record) -> None:
        parts = []
        for arm, contact in zip(ARMS, record.contacts):
            p, n = contact.end_effector_m, contact.normal
            parts.append(f"{arm} at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m, inward "
                         f"({n[0]:.2f}, {n[1]:.2f}), spread {1000 * contact.spread_m:.0f} mm")
        self.get_logger().info(
            f"probe {record.probe}: theta {record.theta_deg[0]:.1f} / {record.theta_deg[1]:.1f}"
            f" deg, epsilon {record.epsilon:.4f}; " + "; ".join(parts))

    # -- the action --------------------------------------------------------------------------
    def _goal_values_ok(self, goal) -> bool:
        values = [goal.object_height_m, goal.residual_threshold, goal.squeeze_force_n,
                  goal.lift_height_m, goal.object_mass_kg]
        if goal.use_object_center:
            values += [goal.object_center.x, goal.object_center.y, goal.object_center.z]
        return (all(math.isfinite(v) for v in values) and goal.max_probes >= 0
                and min(values[:5]) >= 0 and goal.residual_threshold < 1.0)

    def _on_goal(self, goal) -> GoalResponse:
        if not self._goal_values_ok(goal):
            self._warn("grasp goal rejected: values must be finite, >= 0 (threshold < 1)")
            return GoalResponse.REJECT
        missing = [m for link in self._links.values() for m in link.services_ready()]
        if missing:
            self._warn(f"grasp goal rejected: compliance controller not available ({missing})")
            return GoalResponse.REJECT
        with self._lock:
            if not self._goals.admit():
                self._warn("grasp goal rejected: a grasp is running (second_goal_policy reject)")
                return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_accepted(self, goal_handle) -> None:
        with self._lock:
            self._goals.accepted(goal_handle)
        goal_handle.execute()

    def _on_cancel(self, _goal_handle) -> CancelResponse:
        return CancelResponse.ACCEPT

    def _on_release(self, request, response):
        with self._lock:
            if self._goals.running:
                response.success, response.message = False, "a grasp is running"
                return response
            released = self.machine.release()
        if not released:
            response.success, response.message = False, "no object held"
            return response
        outcome = self._wait_outcome(timeout_s=60.0)
        response.success = outcome is not None
        response.message = ("set down and released" if outcome is not None
                            else "release did not finish")
        return response

    def _wait_outcome(self, timeout_s: float, goal_handle=None):
        """Wait for the machine's outcome, forwarding feedback and cancel requests."""
        deadline = time.monotonic() + timeout_s
        cancelled = False
        while rclpy.ok(context=self.context) and time.monotonic() < deadline:
            with self._lock:
                outcome, self._outcome = self._outcome, None
                rows, self._records = self._records, []
                preempt = goal_handle is not None and self._goals.preempted(goal_handle)
                if goal_handle is not None and not cancelled and (
                        goal_handle.is_cancel_requested or preempt):
                    cancelled = True
                    self.machine.cancel(REASON_PREEMPTED if preempt and not
                                        goal_handle.is_cancel_requested else REASON_CANCELLED)
            if goal_handle is not None:
                for record, phase in rows:
                    goal_handle.publish_feedback(self._feedback(record, phase))
            if outcome is not None:
                return outcome
            time.sleep(POLL_S)
        return None

    def _feedback(self, record, phase: str) -> Grasp.Feedback:
        return Grasp.Feedback(
            probe=record.probe, phase=phase, theta_1_deg=float(record.theta_deg[0]),
            theta_2_deg=float(record.theta_deg[1]), epsilon=float(record.epsilon),
            contact_points=[_point(c.contact_point_m) for c in record.contacts],
            contact_normals=[_vector(c.normal) for c in record.contacts],
            force_normals=[_vector(c.force_normal) for c in record.contacts])

    def _execute(self, goal_handle):
        goal = goal_handle.request
        # Wait for a preempted grasp to wind down, then for a held object to be released.
        while True:
            with self._lock:
                if self._goals.start(goal_handle):
                    break
            time.sleep(POLL_S)
        try:
            return self._run_goal(goal_handle, goal)
        finally:
            with self._lock:
                self._goals.finished(goal_handle)

    def _run_goal(self, goal_handle, goal):
        with self._lock:
            releasing = self.machine.release()
        if releasing:
            self.get_logger().info("new grasp goal: setting the held object down first")
            self._wait_outcome(timeout_s=60.0)
        center = (np.array([goal.object_center.x, goal.object_center.y, goal.object_center.z])
                  if goal.use_object_center else None)
        request = GraspGoal(object_center_m=center, object_height_m=goal.object_height_m,
                            residual_threshold=goal.residual_threshold,
                            max_probes=goal.max_probes, squeeze_force_n=goal.squeeze_force_n,
                            lift_height_m=goal.lift_height_m)
        with self._lock:
            self._outcome, self._records = None, []
            try:
                self.machine.start(request, self._t_s if self._t_s is not None else 0.0)
                self._payload.begin(goal.object_mass_kg)
            except GraspError as exc:
                goal_handle.abort()
                return Grasp.Result(success=False, reason=REASON_LIMITS, message=str(exc))
        self.get_logger().info("grasp goal accepted: probing")
        s = self.machine.settings
        budget = (60.0 + (request.max_probes or s.max_probes) * 40.0 + s.hold_s
                  + 3 * s.lift_timeout_s)
        outcome = self._wait_outcome(timeout_s=budget, goal_handle=goal_handle)
        if outcome is None:
            with self._lock:
                self.machine.cancel(REASON_LIMITS, "the grasp did not finish in time")
            outcome = self._wait_outcome(timeout_s=30.0)
        result = Grasp.Result()
        if outcome is not None:
            result.success = outcome.success
            result.reason = outcome.reason
            result.message = outcome.message
            result.epsilon = float(outcome.epsilon) if math.isfinite(outcome.epsilon) else 0.0
            result.probes_used = outcome.probes_used
            result.contact_points = [_point(p) for p in outcome.contact_points_m]
            result.contact_normals = [_vector(n) for n in outcome.contact_normals]
            result.lifted_height_m = float(outcome.lifted_height_m)
        else:
            result.reason, result.message = REASON_LIMITS, "no outcome: inputs stopped?"
        text = (f"grasp {'succeeded' if result.success else 'failed'}: "
                f"{result.reason or 'held'} ({result.message}); {result.probes_used} probes, "
                f"epsilon {result.epsilon:.4f}")
        # One call site per severity: rclpy refuses a second severity at the same line (a
        # success after a failure raised here and aborted the goal).
        if result.success:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        if result.success:
            goal_handle.succeed()
        elif outcome is not None and outcome.reason == REASON_CANCELLED \
                and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        return result


def main(args=None) -> None:
    run_node("grasp_node", GraspNode,
             make_executor=lambda node: MultiThreadedExecutor(num_threads=4),
             startup_errors=(ValueError, GraspSettingsError), args=args)


if __name__ == "__main__":
    main()
