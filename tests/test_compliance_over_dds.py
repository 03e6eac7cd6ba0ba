"""The compliance controller over DDS: a fixture force deflects a compliant end-effector by
about f / k, the arm springs back, and the deflection is reported as a contact."""

import math
import re
import time

import numpy as np
import pytest
import yaml
from conftest import ROOT, NodeProcess
from sensor_msgs.msg import JointState
from ubot5_interfaces.msg import ComplianceState, ContactEvent
from ubot5_interfaces.srv import ApplyEndpointForce, SetControlMode

RADIAL_STIFFNESS_N_PER_M = 250.0
FORCE_N = 8.0
FORCE_STEPS = 8
# Stated tolerance: the simulated joints' static friction (2-7 N at the end-effector before
# the arm moves, compensated in part by the controller) leaves a slowly loaded arm resting
# within about +-1 N of f / k (seen over DDS: 30-32 mm for 32 mm), so the deflection along the
# force must lie within 30 % of f / k; the experiment measures the stiffness itself (within
# 4 %) in-process. At full real time on a loaded machine, stalls of the controller's process
# let the simulator's current commands time out, and friction then leaves 15-60 mm.
TOLERANCE = 0.3


@pytest.fixture(scope="module")
def sim(probe):
    """The simulator at a quarter of real time: on a loaded machine a full-speed simulator runs on
    while the controller's process waits for the CPU (its current commands then time out
    into position holds); at 0.25 it has the slack to stay in step (0.5 failed 3 runs in 8)."""
    proc = NodeProcess(ROOT / "scripts" / "sim.sh", "-p", "seed:=0", "-p",
                       "real_time_factor:=0.25", log_name="compliance_sim")
    probe.subscribe(JointState, "/joint_states")
    try:
        probe.wait_for("/joint_states", count=10, timeout_s=30.0)
    except AssertionError:
        proc.stop()
        raise AssertionError("simulator did not publish /joint_states:\n" + proc.output()
                             ) from None
    yield proc
    proc.stop()


@pytest.fixture(scope="module")
def controller(sim, probe):
    gateway = NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_driver",
                          "motor_interface_node", "--ros-args", "-p", "arms:=[right]",
                          log_name="compliance_gateway")
    node = NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_driver",
                       "compliance_controller_node", "--ros-args", "-p", "arms:=[right]",
                       "-p", f"radial_stiffness_n_per_m:={RADIAL_STIFFNESS_N_PER_M}",
                       "-p", "use_sim_time:=true", "-p", "age_reference:=clock",
                       log_name="compliance_controller")
    probe.subscribe(ComplianceState, "/right_arm/compliance_state", qos=10)
    probe.subscribe(ContactEvent, "/contact_events", qos=10)
    try:
        probe.wait_for("/right_arm/compliance_state", count=20, timeout_s=30.0)
    except AssertionError:
        node.stop()
        gateway.stop()
        raise AssertionError("no compliance_state:\n" + node.output()) from None
    yield node
    node.stop()
    gateway.stop()


def _endpoint(msg) -> np.ndarray:
    p = msg.endpoint_position
    return np.array([p.x, p.y, p.z])


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _settled_state(probe, seconds: float = 0.3, wall_timeout_s: float = 60.0):
    """The arm's state after `seconds` of simulated time (the simulator may run well below
    real time on a loaded machine)."""
    topic = "/right_arm/compliance_state"
    start = _stamp_s(probe.wait_for(topic)[-1])
    deadline = time.monotonic() + wall_timeout_s
    while time.monotonic() < deadline:
        last = probe.messages(topic)[-1]
        if _stamp_s(last) >= start + seconds:
            return last
        time.sleep(0.02)
    raise AssertionError(f"simulated time did not advance {seconds} s in {wall_timeout_s} s")


def _bumper_posture() -> dict:
    path = ROOT / "ros2_ws" / "src" / "ubot5_force" / "config" / "bumper_posture.yaml"
    right = yaml.safe_load(path.read_text())["bumper_posture"]["right"]
    return dict(zip(right["joint_names"], right["positions_rad"]))


def _reach_posture(probe, pub, posture: dict, tolerance_rad: float = 0.05,
                   wall_timeout_s: float = 60.0) -> None:
    """Command `posture` until the encoders show it: a command published before discovery
    has matched the simulator's subscription is lost, and the arm would stay where it was."""
    command = JointState(name=list(posture), position=list(posture.values()))
    deadline = time.monotonic() + wall_timeout_s
    while time.monotonic() < deadline:
        pub.publish(command)
        time.sleep(0.1)
        joints = probe.messages("/joint_states")[-1]
        error = max(abs(joints.position[list(joints.name).index(n)] - q)
                    for n, q in posture.items())
        if error < tolerance_rad:
            return
    raise AssertionError(f"the arm did not reach the bumper posture within {wall_timeout_s} s "
                         f"(error {error:.3f} rad)")


def test_fixture_force_deflects_compliant_arm_by_f_over_k(sim, probe, controller):
    posture = _bumper_posture()
    pub = probe.publisher(JointState, "/joint_position_commands")
    _reach_posture(probe, pub, posture)
    _settled_state(probe, 0.5)
    answer = probe.call(SetControlMode, "/right_arm/set_control_mode",
                        SetControlMode.Request(mode="compliant"))
    assert answer.success, answer.message
    unknown = probe.call(SetControlMode, "/right_arm/set_control_mode",
                         SetControlMode.Request(mode="floppy"))
    assert not unknown.success
    rest = _settled_state(probe, 0.8)
    assert rest.mode == "compliant" and rest.inputs_fresh
    start = _endpoint(rest)
    probe.clear("/contact_events")
    direction = np.array([0.0, -1.0, 0.0])  # a bump from the side
    try:
        # A staircase up to the load (quasi-static, as the experiment's ramps), then a rest.
        for step in range(1, FORCE_STEPS + 1):
            request = ApplyEndpointForce.Request(arm="right", frame_id="base_link", enable=True)
            force = FORCE_N * step / FORCE_STEPS * direction
            request.force_n.x, request.force_n.y, request.force_n.z = force.tolist()
            assert probe.call(ApplyEndpointForce, "/sim/apply_endpoint_force", request).success
            _settled_state(probe, 0.1)
        loaded = _settled_state(probe, 0.8)
        _rearm_while_loaded(probe, loaded)
    finally:
        probe.call(ApplyEndpointForce, "/sim/apply_endpoint_force",
                   ApplyEndpointForce.Request(arm="right", enable=False))
    deflection = float((_endpoint(loaded) - start) @ direction)
    expected = FORCE_N / RADIAL_STIFFNESS_N_PER_M
    print(f"deflection {deflection * 1000:.1f} mm along the force, f/k {expected * 1000:.1f} mm")
    assert abs(deflection - expected) <= TOLERANCE * expected
    assert loaded.mode == "compliant"
    events = [e for e in probe.messages("/contact_events") if e.source == "deflection"
              and _stamp_s(e) <= _stamp_s(loaded)]
    assert events, "no deflection contact event"
    normal = np.array([events[0].contact_normal.x, events[0].contact_normal.y,
                       events[0].contact_normal.z])
    assert normal @ direction > 0.8, normal
    back = _settled_state(probe, 1.5)
    assert np.linalg.norm(_endpoint(back) - start) < 0.6 * expected
    _push_with_force_profile(probe, back)
    hold = probe.call(SetControlMode, "/right_arm/set_control_mode",
                      SetControlMode.Request(mode="hold"))
    assert hold.success
    assert _settled_state(probe, 0.3).mode == "hold"
    assert controller.alive()


def _rearm_while_loaded(probe, loaded):
    """rearm_contacts while the load deflects the arm: the service re-arms the compliant arm
    from where it rests (its answer names the arm and that deflection). What a re-armed
    detector then reports is ContactDetector's (ubot5_force test_contact_detector); a
    backward load after the re-arm was tried here and left out: the bumper-posture arm took
    it 57 mm in one run and 4 mm in another (the side load's release then a change toward
    zero, no contact), so the event's presence depended on the run."""
    from std_srvs.srv import Trigger

    answer = probe.call(Trigger, "/rearm_contacts", Trigger.Request())
    assert answer.success, answer.message
    d = loaded.deflection_m
    rested_mm = 1000 * math.hypot(d.x, d.y)
    found = re.search(r"right \((\d+) mm\)", answer.message)
    assert found, answer.message
    assert abs(int(found.group(1)) - rested_mm) <= 3, (answer.message, rested_mm)


def _push_with_force_profile(probe, rest):
    """The ApplyForceProfile action: a 6 N push along -y (away from the body for the right
    arm) held 0.4 s moves the end-effector that way."""
    from conftest import ActionSide
    from geometry_msgs.msg import Vector3
    from ubot5_interfaces.action import ApplyForceProfile

    side = ActionSide(probe, ApplyForceProfile, "/right_arm/apply_force_profile")
    try:
        assert side.client.wait_for_server(timeout_sec=10.0)
        goal = ApplyForceProfile.Goal(direction=Vector3(x=0.0, y=-1.0, z=0.0), magnitude_n=6.0,
                                      ramp_s=0.2, hold_s=0.4)
        handle = side.wait(side.client.send_goal_async(goal), 10.0, "goal")
        assert handle.accepted
        result = side.wait(handle.get_result_async(), 60.0, "force profile").result
    finally:
        side.close()
    assert result.success, result.message
    start = np.array([result.endpoint_position_start.x, result.endpoint_position_start.y,
                      result.endpoint_position_start.z])
    peak = np.array([result.endpoint_position_peak.x, result.endpoint_position_peak.y,
                     result.endpoint_position_peak.z])
    pushed = start[1] - peak[1]
    print(f"force profile: pushed {1000 * pushed:.1f} mm along -y")
    assert pushed > 0.5 * 6.0 / RADIAL_STIFFNESS_N_PER_M


def test_controller_follows_the_chassis_imu(controller, probe):
    """With `gravity_from_tilt` (the default) the controller takes the IMU, so the arms'
    gravity torques follow a tilting base (the effect itself: test_compliance_core). Its
    sensor subscriptions belong to its hidden companion node (ubot5_node_support.companion_node).
    """
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        subscribers = probe.node.get_subscriptions_info_by_topic("/imu")
        if any(s.node_name == "_compliance_controller_node_companion" for s in subscribers):
            return
        time.sleep(0.2)
    pytest.fail("compliance_controller_node does not subscribe to /imu")
