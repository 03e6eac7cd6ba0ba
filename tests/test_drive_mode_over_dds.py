"""The simulator in drive mode over DDS: cmd_vel moves the robot, odom and the truth follow."""

import time

import pytest
from conftest import ROOT, NodeProcess
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy


@pytest.fixture(scope="module")
def drive_sim(probe):
    proc = NodeProcess(ROOT / "scripts" / "sim.sh", "-p", "mode:=drive", "-p", "seed:=2",
                       log_name="sim_drive")
    probe.subscribe(Odometry, "/odom")
    probe.subscribe(Odometry, "/sim/truth/base_pose", qos=10)
    try:
        probe.wait_for("/sim/truth/base_pose", count=5, timeout_s=30.0)
    except AssertionError:
        proc.stop()
        raise AssertionError("simulator did not publish its truth:\n" + proc.output()) from None
    yield proc
    proc.stop()


def test_cmd_vel_drives_the_robot_and_odom_follows(drive_sim, probe):
    start = probe.wait_for("/sim/truth/base_pose")[-1].pose.pose.position
    pub = probe.publisher(Twist, "/cmd_vel",
                          QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    command = Twist()
    command.linear.x = 0.3
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)  # commands sent before discovery matched the simulator are lost
    assert pub.get_subscription_count() > 0, "the simulator never subscribed to /cmd_vel"

    def sim_time_s():
        stamp = probe.messages("/odom")[-1].header.stamp
        return stamp.sec + stamp.nanosec * 1e-9
    sim_start = sim_time_s()
    while time.monotonic() < deadline:  # 2.5 s of simulated time, whatever the pace
        pub.publish(command)
        time.sleep(0.05)
        if sim_time_s() >= sim_start + 2.5:
            break
    truth = probe.messages("/sim/truth/base_pose")[-1]
    odom = probe.messages("/odom")[-1]
    travelled = truth.pose.pose.position.x - start.x
    assert travelled > 0.4, drive_sim.output()
    assert abs(truth.pose.pose.position.y - start.y) < 0.05
    assert truth.pose.pose.position.z == pytest.approx(0.10, abs=0.01)  # base_link at the axle
    assert odom.pose.pose.position.x == pytest.approx(travelled, abs=0.05)
    assert truth.twist.twist.linear.x == pytest.approx(0.3, abs=0.05)
