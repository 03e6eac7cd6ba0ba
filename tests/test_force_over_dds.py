"""The force estimator node over DDS: self-tare, a known endpoint force, garbage input, the
gravity-aligned wrenches (the simulator's IMU; a fake IMU at a known pitch, then none)."""

import math
import time

import numpy as np
import pytest
from conftest import ROOT, NodeProcess
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import Imu, JointState
from ubot5_interfaces.srv import ApplyEndpointForce

# The streaming estimate (currents as they are, no stiction routine): the simulated gearboxes
# hold loads inside their efficiency band plus stiction with no current change, so a load must
# clearly exceed it to register; 8 N does, but with errors of a few newtons off-axis. Stated
# tolerance: the loaded axis reads at least half the load with the right sign, and
# |f_est - f_applied| <= 0.6 |f_applied|. Accuracy is the static test's and the
# force-accuracy experiment's job.
FORCE_N = 8.0
TOLERANCE = 0.6


@pytest.fixture(scope="module")
def estimator(sim, probe):
    proc = NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_force",
                       "force_estimator_node", log_name="force_estimator")
    probe.subscribe(WrenchStamped, "/right_arm/wrench")
    probe.subscribe(WrenchStamped, "/right_arm/wrench_filtered")
    probe.subscribe(WrenchStamped, "/right_arm/wrench_gravity")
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
    assert loaded[2] <= -0.5 * FORCE_N, f"read {loaded} N for {applied} N"
    error = np.linalg.norm(loaded - applied)
    print(f"idle {idle} N; applied {applied} N, read {loaded} N")
    assert error <= TOLERANCE * FORCE_N, f"read {loaded} N for {applied} N"
    # input stamps are carried through (the probe itself may miss a few messages)
    inputs = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
              for m in probe.messages("/motor_currents")}
    outputs = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
               for m in probe.messages("/right_arm/wrench")}
    overlap = {s for s in outputs if min(inputs) <= s <= max(inputs)}
    assert len(overlap) > 100
    assert len(overlap & inputs) >= 0.8 * len(overlap)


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


def test_four_newtons_static_measurement_over_dds(sim, probe, estimator):
    """The project's static procedure over DDS: tare (motor interface), the stiction routine
    (thesis 3.2) unloaded and again under 4 N; the estimator turns the driver's breakaway
    load torques into right_arm/wrench_static. Stated tolerance: the loaded axis within 35 %
    of the load. In-process (scripts/experiment force_accuracy) the same procedure reads 4 N
    within 2 % in every direction; over DDS the breakaway currents of tilt, pan and twist come
    out lower and vary from run to run (off-axis errors up to ~3 N seen; open in issue 3), so
    this test checks the pipeline and the loaded axis, not the accuracy."""
    from conftest import ActionSide
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_srvs.srv import Trigger
    from ubot5_interfaces.action import ReduceStiction

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.subscribe(WrenchStamped, "/right_arm/wrench_static", qos=latched)
    driver = NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_driver",
                         "motor_interface_node", "--ros-args", "-p", "tare_max_wait_s:=6.0",
                         log_name="force_driver")
    side = ActionSide(probe, ReduceStiction, "/right_arm/reduce_stiction")
    force = np.array([0.0, 0.0, -4.0])

    def reduce_stiction():
        assert side.client.wait_for_server(timeout_sec=20.0), driver.output()
        goal = side.wait(side.client.send_goal_async(ReduceStiction.Goal(arm="right")), 10.0,
                         "goal")
        assert goal.accepted
        result = side.wait(goal.get_result_async(), 60.0, "stiction routine").result
        assert result.success, result.message

    probe.subscribe(JointState, "/motor_current_limits", qos=10)
    try:
        # The driver publishes current limits once its sensor samples flow.
        probe.wait_for("/motor_current_limits", timeout_s=20.0)
        tare = probe.call(Trigger, "/right_arm/tare", Trigger.Request(), timeout_s=20.0)
        assert tare.success, tare.message
        time.sleep(0.3)
        reduce_stiction()  # the static reference
        request = ApplyEndpointForce.Request(arm="right", frame_id="base_link", enable=True)
        request.force_n.x, request.force_n.y, request.force_n.z = force.tolist()
        assert probe.call(ApplyEndpointForce, "/sim/apply_endpoint_force", request).success
        try:
            time.sleep(0.3)
            probe.clear("/right_arm/wrench_static")
            reduce_stiction()
            msg = probe.wait_for("/right_arm/wrench_static", timeout_s=5.0)[-1]
        finally:
            probe.call(ApplyEndpointForce, "/sim/apply_endpoint_force",
                       ApplyEndpointForce.Request(arm="right", enable=False))
        static = np.array([msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z])
        print(f"STATIC {static} N for {force} N")
        assert msg.header.frame_id == "base_link"
        assert abs(static[2] - force[2]) <= 0.35 * abs(force[2]), static
        assert "static reference from breakaway loads" in estimator.output()
    finally:
        side.close()
        driver.stop()


def _by_stamp(msgs):
    return {(m.header.stamp.sec, m.header.stamp.nanosec): np.array(
        [m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]) for m in msgs}


def test_gravity_aligned_wrench_with_the_simulated_imu(sim, probe, estimator):
    """The stand holds the base level: the gravity-aligned wrench is the raw one, rotated by
    the estimated tilt only (IMU bias and noise: well under 3 deg), stamp for stamp."""
    probe.clear("/right_arm/wrench_gravity")
    gravity = probe.wait_for("/right_arm/wrench_gravity", count=50)
    assert gravity[-1].header.frame_id == "base_stabilized"
    raw = _by_stamp(probe.messages("/right_arm/wrench"))
    pairs = [(raw[k], v) for k, v in _by_stamp(gravity).items() if k in raw]
    assert len(pairs) >= 20
    for f_base, f_level in pairs:
        assert np.linalg.norm(f_level) == pytest.approx(np.linalg.norm(f_base), abs=1e-9)
        assert np.linalg.norm(f_level - f_base) <= math.radians(3.0) * np.linalg.norm(f_base)


def test_gravity_aligned_wrench_follows_a_known_pitch_and_stops_when_stale(sim, probe):
    """A second estimator (namespace /tilted) on a fake IMU that reads a 30 deg forward lean,
    stamped like the joint samples: its wrench_gravity is its raw wrench rotated by 30 deg
    about y; when the fake IMU stops, the raw wrenches go on and the gravity-aligned ones stop
    with a warning."""
    proc = NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_force",
                       "force_estimator_node", "--ros-args", "-r", "__ns:=/tilted",
                       "-r", "joint_states:=/joint_states", "-r", "motor_currents:=/motor_currents",
                       "-r", "imu:=/tilted/fake_imu", "-p", "stats_period_s:=0.0",
                       log_name="force_estimator_tilted")
    pub = probe.publisher(Imu, "/tilted/fake_imu")
    pitch = math.radians(30.0)
    fake = Imu()
    fake.linear_acceleration.x = -9.81 * math.sin(pitch)
    fake.linear_acceleration.z = 9.81 * math.cos(pitch)
    probe.subscribe(WrenchStamped, "/tilted/right_arm/wrench")
    probe.subscribe(WrenchStamped, "/tilted/right_arm/wrench_gravity")
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and len(
                probe.messages("/tilted/right_arm/wrench_gravity")) < 100:
            fake.header.stamp = probe.messages("/joint_states")[-1].header.stamp
            pub.publish(fake)
            time.sleep(0.01)
        raw = _by_stamp(probe.messages("/tilted/right_arm/wrench"))
        gravity = _by_stamp(probe.wait_for("/tilted/right_arm/wrench_gravity", count=100,
                                           timeout_s=1.0))
        c, s = math.cos(pitch), math.sin(pitch)
        rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        pairs = [(raw[k], v) for k, v in gravity.items() if k in raw]
        assert len(pairs) >= 50
        for f_base, f_level in pairs:
            np.testing.assert_allclose(f_level, rotation @ f_base, atol=1e-4)
        time.sleep(0.3)  # the fake IMU is silent from here on
        probe.clear("/tilted/right_arm/wrench")
        probe.clear("/tilted/right_arm/wrench_gravity")
        probe.wait_for("/tilted/right_arm/wrench", count=100)
        assert probe.messages("/tilted/right_arm/wrench_gravity") == []
        assert "no gravity-aligned wrench" in proc.output()
        assert proc.alive()
    finally:
        proc.stop()
