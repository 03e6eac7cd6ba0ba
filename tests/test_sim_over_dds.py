"""The simulated uBot-5 over DDS: joint states, motor currents, the force fixture, bad input."""

import time

import numpy as np
from sensor_msgs.msg import JointState
from ubot5_interfaces.srv import ApplyEndpointForce

RIGHT_ARM = [f"right_arm_{j}_joint" for j in ("tilt", "pan", "twist", "elbow")]


def _mean_currents(msgs, names):
    index = [list(msgs[0].name).index(n) for n in names]
    return np.mean([np.asarray(m.effort)[index] for m in msgs], axis=0)


def test_joint_states_have_eleven_joints_at_rate(sim, probe):
    msgs = probe.wait_for("/joint_states", count=50)
    last = msgs[-1]
    assert len(last.name) == 11
    assert len(last.position) == 11 and len(last.velocity) == 11
    assert set(RIGHT_ARM) <= set(last.name)
    # Best-effort sensor data: a busy test machine drops some, so the stamps, not the arrival
    # rate, say the simulator's period: every gap a whole number of 2 ms steps, the least 2 ms.
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs[-50:]])
    steps = np.diff(stamps) / 0.002
    assert np.all(np.abs(steps - np.round(steps)) < 0.05), f"stamp gaps {np.diff(stamps)} s"
    assert np.min(np.round(steps)) == 1, f"least stamp gap {np.min(np.diff(stamps))} s, want 2 ms"
    currents = probe.wait_for("/motor_currents", count=5)[-1]
    assert len(currents.effort) == 11 and list(currents.name) == list(last.name)


def test_endpoint_force_changes_right_arm_currents(sim, probe):
    time.sleep(1.0)  # let the arm settle in position hold
    probe.clear("/motor_currents")
    before = _mean_currents(probe.wait_for("/motor_currents", count=100), RIGHT_ARM)
    request = ApplyEndpointForce.Request(arm="right", frame_id="base_link", enable=True)
    request.force_n.z = -4.0
    response = probe.call(ApplyEndpointForce, "/sim/apply_endpoint_force", request)
    assert response.success, response.message
    time.sleep(1.0)
    probe.clear("/motor_currents")
    during = _mean_currents(probe.wait_for("/motor_currents", count=100), RIGHT_ARM)
    clear = ApplyEndpointForce.Request(arm="right", enable=False)
    assert probe.call(ApplyEndpointForce, "/sim/apply_endpoint_force", clear).success
    change = np.abs(during - before)
    # 4 N at ~0.2 m lever on the tilt joint is ~0.8 N m: a few hundred mA through 3.3 N m/A.
    assert change.max() > 0.05, f"right-arm current change {change} A"


def test_bad_commands_rejected_and_simulator_keeps_publishing(sim, probe):
    pub = probe.publisher(JointState, "/joint_position_commands")
    time.sleep(0.5)
    for bad in (
        JointState(name=["right_arm_tilt_joint"], position=[float("nan")]),
        JointState(name=["no_such_joint"], position=[0.1]),
        JointState(name=["right_arm_tilt_joint", "right_arm_pan_joint"], position=[0.1]),
    ):
        pub.publish(bad)
    time.sleep(0.5)
    probe.clear("/joint_states")
    msgs = probe.wait_for("/joint_states", count=50, timeout_s=10.0)
    assert sim.alive()
    assert all(np.all(np.isfinite(m.position)) for m in msgs)
    log = sim.output()
    assert "NaN or Inf values rejected" in log
    assert "unknown joint 'no_such_joint'" in log
    assert "1 values" in log or "2 joint names but 1 values" in log
