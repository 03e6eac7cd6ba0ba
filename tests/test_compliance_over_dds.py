"""The compliance controller over DDS: a fixture force deflects a compliant end-effector by
about f / k, the arm springs back, and the deflection is reported as a contact."""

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
# Stated tolerance: the simulated joints' static friction (about 3 N at the end-effector,
# compensated in part by the controller) and the gearboxes' efficiency band leave the arm
# resting anywhere in a band of a few newtons around f / k, so the deflection along the force
# must lie within 40 % of f / k; the experiment measures the stiffness from loading ramps.
TOLERANCE = 0.4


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


def _settled_state(probe, seconds: float = 0.3):
    time.sleep(seconds)
    probe.clear("/right_arm/compliance_state")
    return probe.wait_for("/right_arm/compliance_state", count=20)[-1]


def _bumper_posture() -> dict:
    path = ROOT / "ros2_ws" / "src" / "ubot5_force" / "config" / "bumper_posture.yaml"
    right = yaml.safe_load(path.read_text())["bumper_posture"]["right"]
    return dict(zip(right["joint_names"], right["positions_rad"]))


def test_fixture_force_deflects_compliant_arm_by_f_over_k(sim, probe, controller):
    posture = _bumper_posture()
    pub = probe.publisher(JointState, "/joint_position_commands")
    time.sleep(0.3)
    pub.publish(JointState(name=list(posture), position=list(posture.values())))
    time.sleep(1.0)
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
    request = ApplyEndpointForce.Request(arm="right", frame_id="base_link", enable=True)
    request.force_n.x, request.force_n.y, request.force_n.z = (FORCE_N * direction).tolist()
    assert probe.call(ApplyEndpointForce, "/sim/apply_endpoint_force", request).success
    try:
        loaded = _settled_state(probe, 1.5)
    finally:
        probe.call(ApplyEndpointForce, "/sim/apply_endpoint_force",
                   ApplyEndpointForce.Request(arm="right", enable=False))
    deflection = float((_endpoint(loaded) - start) @ direction)
    expected = FORCE_N / RADIAL_STIFFNESS_N_PER_M
    print(f"deflection {deflection * 1000:.1f} mm along the force, f/k {expected * 1000:.1f} mm")
    assert abs(deflection - expected) <= TOLERANCE * expected
    assert loaded.mode == "compliant"
    events = [e for e in probe.messages("/contact_events") if e.source == "deflection"]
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
        result = side.wait(handle.get_result_async(), 20.0, "force profile").result
    finally:
        side.close()
    assert result.success, result.message
    start = np.array([result.endpoint_position_start.x, result.endpoint_position_start.y,
                      result.endpoint_position_start.z])
    peak = np.array([result.endpoint_position_peak.x, result.endpoint_position_peak.y,
                     result.endpoint_position_peak.z])
    print(f"force profile: pushed {1000 * (start[1] - peak[1]):.1f} mm along -y")
    assert start[1] - peak[1] > 0.005
