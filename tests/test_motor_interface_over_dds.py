"""The motor interface node over DDS: tare service, TareState, thermal topics, stiction action."""

import math
import time

from conftest import ROOT, ActionSide, NodeProcess
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

RIGHT = [f"right_arm_{j}_joint" for j in ("tilt", "pan", "twist", "elbow")]
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_tare_and_reduce_stiction_on_the_right_arm(sim, probe):
    from action_msgs.msg import GoalStatus
    from std_srvs.srv import Trigger
    from ubot5_interfaces.action import ReduceStiction
    from ubot5_interfaces.msg import TareState

    probe.subscribe(TareState, "/right_arm/tare_state", qos=LATCHED)
    probe.subscribe(JointState, "/motor_temperatures", qos=10)
    probe.subscribe(JointState, "/motor_current_limits", qos=10)
    probe.subscribe(JointState, "/joint_position_commands", qos=10)
    node = NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_driver",
                       "motor_interface_node", "--ros-args", "-p", "tare_max_wait_s:=6.0",
                       "-p", "stiction_ramp_rate_rad_s:=0.02", log_name="motor_interface")
    try:
        first = probe.wait_for("/right_arm/tare_state", timeout_s=20.0)[0]
        assert first.arm == "right" and len(first.joint_names) == 0  # never tared yet
        temps = probe.wait_for("/motor_temperatures", count=3, timeout_s=10.0)[-1]
        limits = probe.wait_for("/motor_current_limits", count=3, timeout_s=10.0)[-1]
        assert set(RIGHT) <= set(temps.name)
        assert all(25.0 <= t < 60.0 for t in temps.effort)
        assert all(0.0 < a <= 3.0 for a in limits.effort)

        response = probe.call(Trigger, "/right_arm/tare", Trigger.Request(), timeout_s=30.0)
        assert response.success, response.message + "\n" + node.output()
        assert "waiting" in response.message and "s," in response.message
        tare = probe.wait_for("/right_arm/tare_state", count=2, timeout_s=5.0)[-1]
        assert list(tare.joint_names) == RIGHT
        assert len(tare.torques_nm) == len(tare.currents_a) == len(tare.positions_rad) == 4
        assert all(math.isfinite(v) for v in tare.torques_nm)
        assert 0.0 <= tare.settle_wait_s <= 6.5

        side = ActionSide(probe, ReduceStiction, "/right_arm/reduce_stiction")
        try:
            assert side.client.wait_for_server(timeout_sec=10.0), "no reduce_stiction server"
            feedback = []
            goal = ReduceStiction.Goal(arm="right")
            handle = side.wait(side.client.send_goal_async(
                goal, feedback_callback=feedback.append), 10.0, "send_goal")
            assert handle.accepted
            probe.clear("/joint_position_commands")
            # a hang guard only: a loaded machine runs the simulator below real time
            outcome = side.wait(handle.get_result_async(), 90.0, "reduce_stiction")
            _check_first_run(outcome, feedback, probe, node)
            commands = probe.messages("/joint_position_commands")
            midpoints = dict(zip(commands[-1].name, commands[-1].position))
            assert set(midpoints) == set(RIGHT)

            # a second run, cancelled while ramping: the start references come back
            feedback = []
            handle = side.wait(side.client.send_goal_async(
                goal, feedback_callback=feedback.append), 10.0, "send_goal")
            assert handle.accepted
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline and not any(
                    f.feedback.phase == "ramp_up" for f in feedback):
                side.spin_for(0.02)
            side.spin_for(0.2)
            side.wait(handle.cancel_goal_async(), 5.0, "cancel")
            outcome = side.wait(handle.get_result_async(), 10.0, "cancelled reduce_stiction")
        finally:
            side.close()
        assert outcome.status == GoalStatus.STATUS_CANCELED, outcome.result.message
        assert not outcome.result.success
        time.sleep(0.2)
        last = probe.messages("/joint_position_commands")[-1]
        restored = dict(zip(last.name, last.position))
        for joint in RIGHT:
            assert abs(restored[joint] - midpoints[joint]) < 1e-9, (joint, restored, midpoints)

        # garbage on the input topics: warnings, no crash
        bad = probe.publisher(JointState, "/joint_states")
        bad.publish(JointState(name=RIGHT, position=[0.0, 1.0]))
        time.sleep(0.5)
        assert node.alive(), node.output()
        assert probe.call(Trigger, "/right_arm/tare", Trigger.Request(), timeout_s=30.0).success
    finally:
        node.stop()


def _check_first_run(outcome, feedback, probe, node):
    from action_msgs.msg import GoalStatus

    result = outcome.result
    assert outcome.status == GoalStatus.STATUS_SUCCEEDED, (result.message + "\n"
                                                            + node.output())
    assert result.success
    assert list(result.joint_names) == RIGHT
    assert len(result.low_error_rad) == len(result.high_error_rad) == 4
    assert all(h > lo for h, lo in zip(result.high_error_rad, result.low_error_rad))
    assert all(h > lo for h, lo in zip(result.high_current_a, result.low_current_a))
    assert 1.0 < result.duration_s < 30.0
    phases = {f.feedback.phase for f in feedback}
    assert {"ramp_up", "ramp_down"} <= phases
    assert {f.feedback.joint_name for f in feedback} == set(RIGHT)
    assert len(probe.messages("/joint_position_commands")) > 10


def test_current_requests_reach_the_motors_thermally_limited(sim, probe):
    probe.subscribe(JointState, "/joint_current_commands", qos=10)
    probe.subscribe(JointState, "/motor_current_limits", qos=10)
    node = NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_driver",
                       "motor_interface_node", log_name="motor_interface_gateway")
    try:
        limits = probe.wait_for("/motor_current_limits", timeout_s=20.0)[-1]
        allowed = dict(zip(limits.name, limits.effort))["right_arm_pan_joint"]
        assert 1.4 <= allowed <= 3.0  # cold: above the continuous rating, within the H-bridge
        pub = probe.publisher(JointState, "/joint_current_requests")
        time.sleep(0.5)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not probe.messages("/joint_current_commands"):
            pub.publish(JointState(name=["right_arm_pan_joint", "right_arm_elbow_joint"],
                                   effort=[5.0, -0.2]))
            time.sleep(0.05)
        sent = probe.wait_for("/joint_current_commands", timeout_s=1.0)[-1]
        pan, elbow = sent.effort
        assert math.isclose(pan, allowed, rel_tol=0.05), (pan, allowed)
        assert math.isclose(elbow, -0.2)
        assert "thermal limit: right_arm_pan_joint" in node.output()
    finally:
        node.stop()
