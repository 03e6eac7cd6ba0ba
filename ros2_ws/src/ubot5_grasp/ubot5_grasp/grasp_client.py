"""Command-line client of the `grasp` action: one grasp, Table 6.1 printed as it probes.

    ros2 run ubot5_grasp grasp_client [--ready] [--center X Y Z] [--height H]
        [--threshold EPS] [--max-probes N] [--squeeze N] [--lift M] [--mass KG]
        [--release]

--ready publishes the ready posture (config/ready_posture.yaml) on joint_position_commands
and waits `--ready-wait` seconds first; --release calls grasp/release after a success.
Exit code 0 on success, 1 on a failed grasp, 2 when the server is not there.
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from geometry_msgs.msg import Point
from rclpy.action import ActionClient
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from ubot5_interfaces.action import Grasp

from ubot5_grasp.arm_link import COMMAND_QOS
from ubot5_grasp.ready_posture import load_ready_posture


def _parse(argv):
    parser = argparse.ArgumentParser(prog="grasp_client", description=__doc__.split("\n")[0])
    parser.add_argument("--ready", action="store_true", help="move to the ready posture first")
    parser.add_argument("--ready-wait", type=float, default=3.0, help="[s] after --ready")
    parser.add_argument("--center", type=float, nargs=3, metavar=("X", "Y", "Z"),
                        help="approximate object centre [m], base frame")
    parser.add_argument("--height", type=float, default=0.0, help="object height [m]")
    parser.add_argument("--threshold", type=float, default=0.0, help="epsilon threshold")
    parser.add_argument("--max-probes", type=int, default=0)
    parser.add_argument("--squeeze", type=float, default=0.0, help="squeeze force [N]")
    parser.add_argument("--lift", type=float, default=0.0, help="lift height [m]")
    parser.add_argument("--mass", type=float, default=0.0,
                        help="object mass [kg] for a balancing robot's balance model (0: none)")
    parser.add_argument("--release", action="store_true", help="set down and let go after")
    parser.add_argument("--timeout", type=float, default=600.0, help="[s] wall time")
    return parser.parse_args(argv)


def _print_row(feedback) -> None:
    f = feedback.feedback
    if f.phase == "probe":
        print(f"| {f.probe:5d} | {f.theta_1_deg:13.1f} | {f.theta_2_deg:13.1f} | "
              f"{f.epsilon:7.4f} |", flush=True)
    else:
        print(f"  ({f.phase})", flush=True)


def _spin_until(node, future, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not future.done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    return future.done()


def _run(node, args) -> int:
    client = ActionClient(node, Grasp, "grasp")
    if not client.wait_for_server(timeout_sec=20.0):
        print("grasp_client: no 'grasp' action server", file=sys.stderr)
        return 2
    if args.ready:
        posture = load_ready_posture()
        pub = node.create_publisher(JointState, "joint_position_commands", COMMAND_QOS)
        time.sleep(0.5)
        pub.publish(JointState(name=list(posture), position=list(posture.values())))
        end = time.monotonic() + args.ready_wait
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    goal = Grasp.Goal(object_height_m=args.height, residual_threshold=args.threshold,
                      max_probes=args.max_probes, squeeze_force_n=args.squeeze,
                      lift_height_m=args.lift, object_mass_kg=args.mass)
    if args.center is not None:
        goal.use_object_center = True
        goal.object_center = Point(x=args.center[0], y=args.center[1], z=args.center[2])
    print("| probe | theta_1 [deg] | theta_2 [deg] | epsilon |\n|---|---|---|---|", flush=True)
    sent = client.send_goal_async(goal, feedback_callback=_print_row)
    if not _spin_until(node, sent, 20.0) or not sent.result().accepted:
        print("grasp_client: goal rejected (see the grasp node's log)", file=sys.stderr)
        return 1
    done = sent.result().get_result_async()
    if not _spin_until(node, done, args.timeout):
        sent.result().cancel_goal_async()
        print("grasp_client: timed out; cancel sent", file=sys.stderr)
        return 1
    r = done.result().result
    print(f"\nsuccess {r.success}, reason '{r.reason}': {r.message}\n"
          f"probes {r.probes_used}, epsilon {r.epsilon:.4f}, lifted "
          f"{r.lifted_height_m:.3f} m", flush=True)
    if r.success and args.release:
        release = node.create_client(Trigger, "grasp/release")
        if release.wait_for_service(timeout_sec=5.0):
            answer = release.call_async(Trigger.Request())
            if _spin_until(node, answer, 60.0):
                print(f"release: {answer.result().message}", flush=True)
    return 0 if r.success else 1


def main(argv=None) -> None:
    args = _parse(sys.argv[1:] if argv is None else argv)
    rclpy.init()
    node = Node("grasp_client")
    code = 1
    try:
        code = _run(node, args)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main()
