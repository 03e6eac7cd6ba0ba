"""ros2 action list | send_goal."""

from ros2lite.graph import add_spin_time_argument, get_actions, settle_discovery
from ros2lite.interface_types import get_action_class
from ros2lite.message_yaml import message_from_yaml, message_to_yaml
from ros2lite.ros_session import RosSession

GOAL_STATUS_NAMES = ('UNKNOWN', 'ACCEPTED', 'EXECUTING', 'CANCELING', 'SUCCEEDED', 'CANCELED',
                     'ABORTED')
TERMINAL_STATUSES = (4, 5, 6)
CANCEL_TIMEOUT = 5.0
LATE_ACCEPT_TIMEOUT = 2.0


def add_sub_verbs(subparsers):
    parser = subparsers.add_parser('list', help='Output a list of action names')
    parser.add_argument('-t', '--show-types', action='store_true',
                        help='Additionally show the action type')
    parser.add_argument('-c', '--count-actions', action='store_true',
                        help='Only display the number of actions discovered')
    add_spin_time_argument(parser)
    parser.set_defaults(main=list_actions)

    parser = subparsers.add_parser('send_goal', help='Send an action goal')
    parser.add_argument('action_name', help="Name of the ROS action (e.g. '/fibonacci')")
    parser.add_argument('action_type',
                        help="Type of the ROS action (e.g. 'example_interfaces/action/Fibonacci')")
    parser.add_argument('goal', nargs='?', default='{}',
                        help="Goal request values in YAML format (e.g. '{order: 10}')")
    parser.add_argument('-f', '--feedback', action='store_true',
                        help='Echo feedback messages for the goal')
    parser.set_defaults(main=send_goal)


def goal_status_name(status):
    if 0 <= status < len(GOAL_STATUS_NAMES):
        return GOAL_STATUS_NAMES[status]
    return 'UNKNOWN'


def list_actions(args):
    with RosSession() as ros:
        settle_discovery(ros, args.spin_time)
        actions = get_actions(ros.node)
    if args.count_actions:
        print(len(actions))
        return 0
    for name, types in actions:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _print_feedback(feedback_message):
    print(f'Feedback:\n    {message_to_yaml(feedback_message.feedback)}')


def send_goal(args):
    action_class = get_action_class(args.action_type)
    try:
        goal, _ = message_from_yaml(action_class.Goal, args.goal)
    except ValueError as exc:
        return f'Failed to populate message fields: {exc}'

    # Ctrl-C arrives as KeyboardInterrupt with the context still up (see ros_session), so
    # the goal can still be cancelled.
    with RosSession() as ros:
        from rclpy.action import ActionClient

        client = ActionClient(ros.node, action_class, args.action_name)
        print('Waiting for an action server to become available...')
        ros.wait_for(client.server_is_ready, period=0.1)
        print(f'Sending goal:\n     {message_to_yaml(goal)}')
        goal_future = client.send_goal_async(
            goal, feedback_callback=_print_feedback if args.feedback else None)
        goal_handle = None
        try:
            ros.spin_until(goal_future)
            goal_handle = goal_future.result()
            if goal_handle is None:
                raise RuntimeError(
                    f'Exception while sending goal: {goal_future.exception()!r}')
            if not goal_handle.accepted:
                print('Goal was rejected.')
                return 0
            print(f'Goal accepted with ID: {bytes(goal_handle.goal_id.uuid).hex()}\n')
            result_future = goal_handle.get_result_async()
            ros.spin_until(result_future)
            result = result_future.result()
            if result is None:
                raise RuntimeError(
                    f'Exception while getting result: {result_future.exception()!r}')
            goal_handle = None
            print(f'Result:\n    {message_to_yaml(result.result)}')
            print(f'Goal finished with status: {goal_status_name(result.status)}')
        except KeyboardInterrupt:
            if goal_handle is None and not goal_future.done():
                ros.spin_until(goal_future, timeout_sec=LATE_ACCEPT_TIMEOUT)
                if goal_future.done() and goal_future.result() is not None:
                    goal_handle = goal_future.result()
            if goal_handle is not None and goal_handle.accepted:
                _cancel(ros, goal_handle)
            raise
    return 0


def _cancel(ros, goal_handle):
    if goal_handle.status in TERMINAL_STATUSES:
        return
    print('Canceling goal...')
    cancel_future = goal_handle.cancel_goal_async()
    ros.spin_until(cancel_future, timeout_sec=CANCEL_TIMEOUT)
    response = cancel_future.result() if cancel_future.done() else None
    if response is None or len(response.goals_canceling) == 0:
        print('Failed to cancel goal')
    else:
        print('Goal canceled.')
