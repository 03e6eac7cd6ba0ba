"""The grasp action server over DDS, through the node graph (simulator, motor interface,
compliance controller, grasp server): a goal is accepted and a second one rejected while it
runs, the first probe comes back as feedback (a Table 6.1 row), and a cancel leaves the arms
compliant and clear of the bucket with reason "cancelled"; a goal that gives the object's mass
hands it to the balance controller's `balance/set_payload` for the lift and the hold; under
`second_goal_policy: preempt` a second goal preempts the running one."""

import math
import time

import numpy as np
import pytest
from action_msgs.msg import GoalStatus
from conftest import ROOT, ActionSide, NodeProcess
from geometry_msgs.msg import Point
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from ubot5_interfaces.action import Grasp
from ubot5_interfaces.msg import ComplianceState
from ubot5_interfaces.srv import SetPayload, SpawnBucket

ROS2 = ROOT / "scripts" / "bin" / "ros2"
GRASP_CONFIG = ROOT / "ros2_ws" / "src" / "ubot5_grasp" / "config" / "grasp.yaml"
# The simulator's default bucket: base centre (0.23, 0, 0.43) m in the world, 0.25 m tall;
# base_link is 0.11 m above the floor in the stand.
BUCKET_CENTER_BASE = (0.23, 0.0, 0.43 + 0.125 - 0.11)
BUCKET_RADIUS_M = 0.2032 / 2


@pytest.fixture(scope="module")
def stack(probe):
    """Simulator at half real time (a loaded machine keeps up), current gateway, compliance
    controller (currents up to twice the rating, as for grasping) and the grasp server."""
    procs = [NodeProcess(ROOT / "scripts" / "sim.sh", "-p", "seed:=0", "-p",
                         "real_time_factor:=0.25", log_name="grasp_sim")]
    probe.subscribe(JointState, "/joint_states")
    try:
        probe.wait_for("/joint_states", count=10, timeout_s=30.0)
        procs.append(NodeProcess(ROS2, "run", "ubot5_driver", "motor_interface_node",
                                 log_name="grasp_gateway"))
        procs.append(NodeProcess(ROS2, "run", "ubot5_driver", "compliance_controller_node",
                                 "--ros-args", "-p", "use_sim_time:=true", "-p",
                                 "age_reference:=clock", "-p", "current_limit_fraction:=2.0",
                                 log_name="grasp_compliance"))
        procs.append(NodeProcess(ROS2, "run", "ubot5_grasp", "grasp", "--ros-args",
                                 "--params-file", str(GRASP_CONFIG), log_name="grasp_server"))
        for arm in ("left", "right"):
            probe.subscribe(ComplianceState, f"/{arm}_arm/compliance_state", qos=10)
            probe.wait_for(f"/{arm}_arm/compliance_state", count=5, timeout_s=40.0)
    except AssertionError as exc:
        logs = "\n".join(p.output()[-3000:] for p in procs)
        for p in reversed(procs):
            p.stop()
        raise AssertionError(f"{exc}\n{logs}") from None
    yield procs
    for p in reversed(procs):
        p.stop()


def _sim_time(probe) -> float:
    stamp = probe.messages("/left_arm/compliance_state")[-1].header.stamp
    return stamp.sec + 1e-9 * stamp.nanosec


def _wait_sim(probe, seconds: float, wall_timeout_s: float = 60.0) -> None:
    start = _sim_time(probe)
    deadline = time.monotonic() + wall_timeout_s
    while _sim_time(probe) < start + seconds:
        assert time.monotonic() < deadline, "simulated time stopped"
        time.sleep(0.05)


def _send_once_ready(side, goal, timeout_s: float):
    """The goal sent until accepted or `timeout_s` [s] has passed: a grasp server just started
    rejects goals (and logs why) until it has found the compliance controller's services."""
    deadline = time.monotonic() + timeout_s
    while True:
        handle = side.wait(side.client.send_goal_async(goal), 20.0, "goal")
        if handle.accepted or time.monotonic() > deadline:
            return handle
        side.spin_for(0.5)


def _goal() -> Grasp.Goal:
    goal = Grasp.Goal(use_object_center=True, object_height_m=0.25)
    goal.object_center = Point(x=BUCKET_CENTER_BASE[0], y=BUCKET_CENTER_BASE[1],
                               z=BUCKET_CENTER_BASE[2])
    return goal


@pytest.fixture(scope="module")
def bucket(stack, probe):
    """The arms in the ready posture and the simulator's default bucket on its pedestal."""
    from ubot5_grasp.ready_posture import load_ready_posture

    posture = load_ready_posture()
    pub = probe.publisher(JointState, "/joint_position_commands")
    time.sleep(0.3)
    pub.publish(JointState(name=list(posture), position=list(posture.values())))
    _wait_sim(probe, 1.5)
    spawned = probe.call(SpawnBucket, "/sim/spawn_bucket", SpawnBucket.Request())
    assert spawned.success, spawned.message


def test_grasp_round_trip_with_feedback_and_cancel(bucket, probe):
    side = ActionSide(probe, Grasp, "grasp")
    feedback = []
    try:
        assert side.client.wait_for_server(timeout_sec=20.0)
        bad = _goal()
        bad.object_center.x = math.nan
        rejected = side.wait(side.client.send_goal_async(bad), 20.0, "NaN goal")
        assert not rejected.accepted
        handle = side.wait(side.client.send_goal_async(_goal(), feedback_callback=feedback.append),
                           20.0, "goal")
        assert handle.accepted
        second = side.wait(side.client.send_goal_async(_goal()), 20.0, "second goal")
        assert not second.accepted  # second_goal_policy: reject
        deadline = time.monotonic() + 60.0
        while not any(f.feedback.phase == "probe" for f in feedback):
            assert time.monotonic() < deadline, "no probe feedback within 60 s"
            side.spin_for(0.1)
        row = next(f.feedback for f in feedback if f.feedback.phase == "probe")
        assert row.probe == 1
        # The left arm touches the bucket's +y side, the right arm its -y side.
        assert 45.0 < row.theta_1_deg < 135.0 and 225.0 < row.theta_2_deg < 315.0
        assert 0.0 <= row.epsilon <= 1.0
        assert len(row.contact_points) == 2 and len(row.contact_normals) == 2
        for point, normal in zip(row.contact_points, row.contact_normals):
            radial = np.hypot(point.x - BUCKET_CENTER_BASE[0], point.y - BUCKET_CENTER_BASE[1])
            assert abs(radial - BUCKET_RADIUS_M) < 0.03
            assert np.hypot(normal.x, normal.y) == pytest.approx(1.0, abs=1e-6)
        cancel = side.wait(handle.cancel_goal_async(), 20.0, "cancel")
        assert cancel.goals_canceling
        done = side.wait(handle.get_result_async(), 60.0, "result after cancel")
    finally:
        side.close()
    assert done.status == GoalStatus.STATUS_CANCELED
    assert not done.result.success and done.result.reason == "cancelled"
    assert done.result.probes_used >= 1
    _wait_sim(probe, 0.3)
    for arm in ("left", "right"):
        state = probe.messages(f"/{arm}_arm/compliance_state")[-1]
        assert state.mode == "compliant"
        p = state.endpoint_position
        clearance = np.hypot(p.x - BUCKET_CENTER_BASE[0], p.y - BUCKET_CENTER_BASE[1])
        assert clearance > BUCKET_RADIUS_M + 0.04  # released: off the bucket's surface


def test_a_held_mass_goes_to_the_balance_model_from_the_lift_until_the_release(bucket, probe):
    """A goal with the object's mass: the grasp server sends it to `balance/set_payload` (a
    stand-in server here; the robot is in its stand) as the lift begins, at the hands, ramped,
    and 0 kg when `grasp/release` sets the object down."""
    received = []  # (request, the grasp's phase feedback seen so far)
    phases = []

    def on_request(request, response):
        received.append((request, list(phases)))
        response.success, response.message = True, "recorded"
        return response

    server = probe.node.create_service(SetPayload, "/balance/set_payload", on_request)
    side = ActionSide(probe, Grasp, "grasp")
    try:
        assert side.client.wait_for_server(timeout_sec=20.0)
        goal = _goal()
        goal.object_mass_kg = -1.0
        assert not side.wait(side.client.send_goal_async(goal), 20.0, "negative mass").accepted
        goal.object_mass_kg = 1.88
        handle = side.wait(side.client.send_goal_async(
            goal, feedback_callback=lambda f: phases.append(f.feedback.phase)), 20.0, "goal")
        assert handle.accepted
        done = side.wait(handle.get_result_async(), 600.0, "grasp result")
        assert done.result.success, done.result.message
        assert phases.count("lift") == 1
        assert len(received) >= 1
        first, seen = received[0]
        # Sent as the lift began: after the probe, before the hold (the "lift" row reaches
        # the test a poll later than the request; the squeeze's shares the probe's row).
        assert "probe" in seen and "hold" not in seen, (seen, phases)
        assert first.mass_kg == pytest.approx(1.88) and first.ramp_s == pytest.approx(1.0)
        hands = [probe.messages(f"/{arm}_arm/compliance_state")[-1].endpoint_position
                 for arm in ("left", "right")]
        middle = np.mean([[p.x, p.y, p.z] for p in hands], axis=0)
        sent = received[-1][0].position_m
        # The last point sent is within the re-send threshold (2 cm) of the held hands.
        assert np.linalg.norm(middle - [sent.x, sent.y, sent.z]) < 0.03
        assert all(r.mass_kg == pytest.approx(1.88) for r, _ in received)
        count = len(received)
        released = probe.call(Trigger, "/grasp/release", Trigger.Request(), timeout_s=90.0)
        assert released.success, released.message
        assert len(received) == count + 1 and received[-1][0].mass_kg == 0.0
    finally:
        side.close()
        probe.node.destroy_service(server)


def test_a_second_goal_preempts_the_running_one_under_the_preempt_policy(bucket, stack, probe):
    """The grasp server restarted with `second_goal_policy:=preempt`: a second goal while the
    first runs is accepted, the first ends aborted with reason "preempted", and the second
    then runs (its first probe comes back as feedback) until it is cancelled."""
    index = next(i for i, p in enumerate(stack) if "grasp_server" in p.log_path.name)
    stack[index].stop()
    stack[index] = NodeProcess(ROS2, "run", "ubot5_grasp", "grasp", "--ros-args",
                               "--params-file", str(GRASP_CONFIG), "-p",
                               "second_goal_policy:=preempt", log_name="grasp_server_preempt")
    side = ActionSide(probe, Grasp, "grasp")
    feedback = []
    try:
        assert side.client.wait_for_server(timeout_sec=30.0), stack[index].output()[-2000:]
        first = _send_once_ready(side, _goal(), 30.0)
        assert first.accepted, stack[index].output()[-2000:]
        side.spin_for(3.0)  # the first goal is running
        second = side.wait(side.client.send_goal_async(
            _goal(), feedback_callback=feedback.append), 20.0, "second goal")
        assert second.accepted
        preempted = side.wait(first.get_result_async(), 90.0, "the preempted goal's result")
        assert preempted.status == GoalStatus.STATUS_ABORTED
        assert preempted.result.reason == "preempted", preempted.result.message
        deadline = time.monotonic() + 90.0
        while not any(f.feedback.phase == "probe" for f in feedback):
            assert time.monotonic() < deadline, "the second goal sent no probe within 90 s"
            side.spin_for(0.1)
        side.wait(second.cancel_goal_async(), 20.0, "cancel")
        done = side.wait(second.get_result_async(), 60.0, "the second goal's result")
    finally:
        side.close()
    assert done.status == GoalStatus.STATUS_CANCELED and done.result.reason == "cancelled"
    assert done.result.probes_used >= 1
