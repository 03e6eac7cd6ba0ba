"""The force estimator node over DDS: self-tare, a known endpoint force, garbage input."""

import math
import time

import numpy as np
import pytest
from conftest import ROOT, NodeProcess
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from ubot5_interfaces.srv import ApplyEndpointForce

# Stiction in the simulated joints holds ~3 N at the end-effector with no current change, so
# a load must clearly exceed it to register; 8 N does. This test checks the estimator reads
# the applied force within a coarse band (direction and magnitude); the accuracy figures are
# the force-accuracy experiment's job. Tolerance: |f_est - f_applied| <= 0.5 |f_applied|.
FORCE_N = 8.0
TOLERANCE = 0.5


@pytest.fixture(scope="module")
def estimator(sim, probe):
    proc = NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_force",
                       "force_estimator_node", log_name="force_estimator")
    probe.subscribe(WrenchStamped, "/right_arm/wrench")
    probe.subscribe(WrenchStamped, "/right_arm/wrench_filtered")
    try:
        probe.wait_for("/right_arm/wrench", count=50, timeout_s=30.0)
    except AssertionError:
        proc.stop()
        raise AssertionError("no right_arm/wrench:\n" + proc.output()) from None
    yield proc
    proc.stop()


def _mean_force(msgs):
    return np.mean([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in msgs], 0)


def test_self_tares_and_reads_applied_force(sim, probe, estimator):
    assert "tared on the first good sample" in estimator.output()
    msgs = probe.wait_for("/right_arm/wrench", count=10)
    assert msgs[-1].header.frame_id == "base_link"
    time.sleep(1.0)
    probe.clear("/right_arm/wrench_filtered")
    idle = _mean_force(probe.wait_for("/right_arm/wrench_filtered", count=100))
    assert np.linalg.norm(idle) < 2.0, f"unloaded arm reads {idle} N"

    request = ApplyEndpointForce.Request(arm="right", frame_id="base_link", enable=True)
    request.force_n.z = -FORCE_N
    assert probe.call(ApplyEndpointForce, "/sim/apply_endpoint_force", request).success
    try:
        time.sleep(1.5)
        probe.clear("/right_arm/wrench_filtered")
        loaded = _mean_force(probe.wait_for("/right_arm/wrench_filtered", count=250))
    finally:
        clear = ApplyEndpointForce.Request(arm="right", enable=False)
        probe.call(ApplyEndpointForce, "/sim/apply_endpoint_force", clear)
    applied = np.array([0.0, 0.0, -FORCE_N])
    error = np.linalg.norm(loaded - applied)
    print(f"idle {idle} N; applied {applied} N, read {loaded} N")
    assert error <= TOLERANCE * FORCE_N, f"read {loaded} N for {applied} N"
    # input stamps are carried through
    stamps = {(m.header.stamp.sec, m.header.stamp.nanosec)
              for m in probe.messages("/motor_currents")}
    wrench = probe.messages("/right_arm/wrench")[-1]
    assert (wrench.header.stamp.sec, wrench.header.stamp.nanosec) in stamps


def test_malformed_currents_never_give_nan(sim, probe, estimator):
    pub = probe.publisher(JointState, "/motor_currents")
    time.sleep(0.5)
    last = probe.messages("/joint_states")[-1]
    names = list(last.name)
    probe.clear("/right_arm/wrench")
    for _ in range(20):
        stamp = probe.messages("/joint_states")[-1].header.stamp  # pairs with a real sample
        for bad in (
            JointState(name=names, effort=[float("nan")] * len(names)),
            JointState(name=names, effort=[0.1] * (len(names) - 1)),
            JointState(name=names[:-1] + ["no_such_joint"], effort=[0.1] * len(names)),
        ):
            bad.header.stamp = stamp
            pub.publish(bad)
        time.sleep(0.01)
    time.sleep(0.5)
    msgs = probe.wait_for("/right_arm/wrench", count=100)
    values = [v for m in msgs for v in (m.wrench.force.x, m.wrench.force.y, m.wrench.force.z)]
    assert all(math.isfinite(v) for v in values)
    assert estimator.alive()
    assert "no wrench" in estimator.output()
