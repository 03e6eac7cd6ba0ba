"""The balancing robot over DDS: simulator in balance mode and balance_node (wheel currents
straight to the motors); 30 s of simulated time driving and turning while the right arm swings;
a payload put into the balance model over balance/set_payload."""

import math
import time

import numpy as np
import pytest
from conftest import ROOT, NodeProcess
from geometry_msgs.msg import Point, Twist
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from ubot5_interfaces.msg import BalanceState
from ubot5_interfaces.srv import SetPayload

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
SIM_SECONDS = 30.0
# A 500 Hz loop over DDS needs its node scheduled every 2 ms of simulated time, which a busy
# 2-core machine (simulator, controller, probe, pytest, other jobs) cannot promise: the
# simulator waits for each period's wheel command (lockstep, up to 50 ms wall), so this tests
# the node graph's function, not the machine's scheduling.
REAL_TIME_FACTOR = 1.0
LOCKSTEP_TIMEOUT_S = 0.05


def _pitch(q) -> float:
    return math.asin(max(-1.0, min(1.0, 2.0 * (q.w * q.y - q.z * q.x))))


def _twist_at(t_s: float) -> tuple[float, float]:
    """The drive schedule: forward, a turn, back, stand [m/s], [rad/s]."""
    if t_s < 10.0:
        return 0.35, 0.0
    if t_s < 14.0:
        return 0.1, 0.6
    if t_s < 22.0:
        return -0.2, 0.0
    return 0.0, 0.0


@pytest.fixture(scope="module")
def balancing(probe):
    procs = [NodeProcess(ROOT / "scripts" / "sim.sh", "-p", "mode:=balance", "-p", "seed:=3",
                         "-p", f"real_time_factor:={REAL_TIME_FACTOR}",
                         "-p", f"lockstep_timeout_s:={LOCKSTEP_TIMEOUT_S}",
                         log_name="sim_balance")]
    probe.subscribe(Odometry, "/sim/truth/base_pose", qos=10, keep=20000)
    probe.subscribe(BalanceState, "/balance/state", qos=RELIABLE, keep=20000)
    probe.subscribe(JointState, "/joint_states", keep=200)
    probe.subscribe(Imu, "/imu", keep=200)
    try:
        probe.wait_for("/imu", count=10, timeout_s=30.0)
        procs.append(NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_driver",
                                 "balance_node", log_name="balance_node"))
        probe.wait_for("/balance/state", count=5, timeout_s=30.0)
    except AssertionError:
        logs = "\n".join(p.output()[-3000:] for p in procs)
        for p in procs:
            p.stop()
        raise AssertionError("balancing graph did not come up:\n" + logs) from None
    yield procs
    for p in reversed(procs):
        p.stop()


def test_imu_reads_gravity_and_rates(balancing, probe):
    imu = probe.messages("/imu")[-1]
    assert imu.header.frame_id == "imu_link"
    assert imu.linear_acceleration.z == pytest.approx(9.81, abs=1.0)
    assert abs(imu.angular_velocity.y) < 1.0
    assert imu.orientation_covariance[0] == -1.0


def test_balances_30_s_while_driving_and_moving_an_arm(balancing, probe):
    cmd = probe.publisher(Twist, "/cmd_vel", RELIABLE)
    arm = probe.publisher(JointState, "/joint_position_commands", RELIABLE)
    start_pose = probe.wait_for("/sim/truth/base_pose")[-1]
    t0 = start_pose.header.stamp.sec + start_pose.header.stamp.nanosec * 1e-9
    probe.clear("/sim/truth/base_pose")
    probe.clear("/balance/state")
    tilt_max = 0.0
    # a guard against a stalled graph, not a speed test: a loaded 2-core machine ran the
    # lockstep loop at 0.23 of real time (27.7 s simulated in 120 s wall)
    deadline = time.monotonic() + 10 * SIM_SECONDS / REAL_TIME_FACTOR
    sim_t = 0.0
    while sim_t < SIM_SECONDS and time.monotonic() < deadline:
        poses = probe.messages("/sim/truth/base_pose")
        if poses:
            stamp = poses[-1].header.stamp
            sim_t = stamp.sec + stamp.nanosec * 1e-9 - t0
        linear, angular = _twist_at(sim_t)
        command = Twist()
        command.linear.x, command.angular.z = linear, angular
        cmd.publish(command)
        tilt = 0.6 * (1 - math.cos(2 * math.pi * sim_t / 6.0))  # 0 .. 1.2 rad, 6 s period
        arm.publish(JointState(name=["right_arm_tilt_joint", "right_arm_elbow_joint"],
                               position=[tilt, -1.0]))
        joints = probe.messages("/joint_states")
        if joints:
            tilt_max = max(tilt_max, joints[-1].position[
                list(joints[-1].name).index("right_arm_tilt_joint")])
        time.sleep(0.05)
    logs = "\n".join(p.output()[-2000:] for p in balancing)
    assert sim_t >= SIM_SECONDS, f"only {sim_t:.1f} s of simulated time\n{logs}"
    states = probe.messages("/balance/state")
    poses = probe.messages("/sim/truth/base_pose")
    assert states and all(s.state == "balancing" for s in states), logs
    assert states[-1].falls == 0
    pitches = np.degrees([_pitch(p.pose.pose.orientation) for p in poses])
    start = start_pose.pose.pose.position
    xy = np.array([[p.pose.pose.position.x - start.x, p.pose.pose.position.y - start.y]
                   for p in poses])
    assert np.max(np.abs(pitches)) < 15.0, f"peak pitch {np.max(np.abs(pitches)):.1f} deg"
    farthest = np.max(np.linalg.norm(xy, axis=1))
    path = np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))
    assert farthest > 2.0, f"got only {farthest:.2f} m away"  # ~0.35 m/s for 10 s
    # 3.5 m forward, 0.4 m while turning, 1.6 m backward.
    assert path == pytest.approx(5.5, abs=1.0), f"path {path:.2f} m"
    assert tilt_max > 1.0  # the arm really swung
    speeds = [s.speed_m_s for s in states]
    assert max(speeds) == pytest.approx(0.35, abs=0.15)
    # Nothing pushes the robot: the observed external load is the model's error only
    # (in-process, driving: |force| < 5 N, |moment| < 1 N m).
    loads = np.array([[s.load_force_n, s.load_moment_nm] for s in states])
    assert np.all(np.isfinite(loads)) and np.any(loads != 0.0)
    assert np.percentile(np.abs(loads[:, 0]), 95) < 8.0, "observed force"
    assert np.percentile(np.abs(loads[:, 1]), 95) < 2.0, "observed moment"


def _wait_state(probe, predicate, timeout_s: float = 30.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        states = probe.messages("/balance/state")
        if states and predicate(states[-1]):
            return states[-1]
        time.sleep(0.05)
    last = probe.messages("/balance/state")
    raise AssertionError(f"balance/state never matched; last {last[-1] if last else None}")


def test_a_payload_over_the_service_moves_the_model_equilibrium(balancing, probe):
    from ubot5_driver.balance_model import WHEEL_JOINTS, BalanceModel, Payload

    def request(mass_kg, x=0.3, ramp_s=0.5):
        return SetPayload.Request(mass_kg=mass_kg, position_m=Point(x=x, z=0.45), ramp_s=ramp_s)

    for bad, words in ((request(math.nan), "mass"), (request(1.0, x=3.0), "axle"),
                       (request(1.0, ramp_s=-1.0), "ramp")):
        answer = probe.call(SetPayload, "/balance/set_payload", bad)
        assert not answer.success and words in answer.message, answer.message
    assert _wait_state(probe, lambda s: True).payload_mass_kg == 0.0
    joints = probe.messages("/joint_states")[-1]
    posture = {n: q for n, q in zip(joints.name, joints.position) if n not in WHEEL_JOINTS}
    model = BalanceModel()
    bare = model.parameters(posture).equilibrium_pitch_rad
    shift = model.parameters(posture, Payload(1.0, (0.3, 0.0, 0.45))).equilibrium_pitch_rad - bare
    assert shift < -0.01  # 1 kg 0.3 m ahead: the model leans back

    answer = probe.call(SetPayload, "/balance/set_payload", request(1.0))
    assert answer.success, answer.message
    held = _wait_state(probe, lambda s: abs(s.payload_mass_kg - 1.0) < 0.035)
    assert held.state == "balancing"
    assert held.equilibrium_pitch_rad - bare == pytest.approx(shift, abs=0.25 * abs(shift))
    assert probe.call(SetPayload, "/balance/set_payload", request(0.0, ramp_s=0.0)).success
    dropped = _wait_state(probe, lambda s: s.payload_mass_kg == 0.0)
    assert dropped.equilibrium_pitch_rad == pytest.approx(bare, abs=0.25 * abs(shift))
    assert dropped.state == "balancing" and dropped.falls == 0
