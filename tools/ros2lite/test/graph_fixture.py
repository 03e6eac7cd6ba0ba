"""A small ROS graph for the ros2lite DDS tests (run as a subprocess).

Node /ros2lite_fixture with:
  topics    /ros2lite_test/chatter  std_msgs/msg/String       reliable, 20 Hz, 'hello: N'
            /ros2lite_test/joints   sensor_msgs/msg/JointState best effort, 20 Hz
            /ros2lite_test/latched  std_msgs/msg/String       transient local, published once
  listens   /ros2lite_test/commands std_msgs/msg/String       prints 'received: <data>'
  services  /ros2lite_test/trigger  std_srvs/srv/Trigger      'triggered N'
            /ros2lite_test/set_bool std_srvs/srv/SetBool      echoes data
  action    /ros2lite_test/action   (type from --action TYPE, if given): accepts every goal,
            sends one default feedback and succeeds with a default result.
Prints READY when everything exists; exits cleanly on SIGINT/SIGTERM.
"""

import argparse
import importlib
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

PREFIX = '/ros2lite_test'
JOINT_NAMES = ['shoulder', 'elbow']
JOINT_POSITIONS = [0.1, 1.5e-05]


def import_action(type_string):
    package, kind, name = type_string.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def build(node, action_type):
    counter = {'chatter': 0, 'trigger': 0}
    chatter = node.create_publisher(String, f'{PREFIX}/chatter', 10)
    joints = node.create_publisher(
        JointState, f'{PREFIX}/joints',
        QoSProfile(depth=10, reliability=QoSReliabilityPolicy.BEST_EFFORT))
    latched = node.create_publisher(
        String, f'{PREFIX}/latched',
        QoSProfile(depth=1, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
    latched.publish(String(data='latched value'))

    def tick():
        counter['chatter'] += 1
        chatter.publish(String(data=f"hello: {counter['chatter']}"))
        joints.publish(JointState(name=JOINT_NAMES, position=JOINT_POSITIONS))

    node.create_timer(0.05, tick)
    node.create_subscription(
        String, f'{PREFIX}/commands', lambda msg: print(f'received: {msg.data}', flush=True), 10)

    def trigger(request, response):
        counter['trigger'] += 1
        response.success = True
        response.message = f"triggered {counter['trigger']}"
        return response

    def set_bool(request, response):
        response.success = request.data
        response.message = f'data was {request.data}'
        return response

    node.create_service(Trigger, f'{PREFIX}/trigger', trigger)
    node.create_service(SetBool, f'{PREFIX}/set_bool', set_bool)

    if action_type:
        from rclpy.action import ActionServer
        action_class = import_action(action_type)

        def execute(goal_handle):
            goal_handle.publish_feedback(action_class.Feedback())
            goal_handle.succeed()
            return action_class.Result()

        node.ros2lite_action_server = ActionServer(
            node, action_class, f'{PREFIX}/action', execute)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--action', default=None, help='pkg/action/Name to serve')
    args = parser.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())

    rclpy.init()
    node = rclpy.create_node('ros2lite_fixture')
    executor = MultiThreadedExecutor()
    executor.add_node(node)
    try:
        build(node, args.action)
        print('READY', flush=True)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
