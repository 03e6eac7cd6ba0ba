"""ros2 topic list | info | type | find | echo | hz | pub."""

import math
import threading

from ros2lite.graph import (
    absolute_name,
    add_spin_time_argument,
    filter_hidden,
    print_entities_of_type,
    print_entity_types,
    settle_discovery,
    topic_types,
    wait_for_entity,
)
from ros2lite.interface_types import get_message_class
from ros2lite.message_csv import message_to_csv
from ros2lite.message_yaml import is_message, message_from_yaml, message_to_yaml
from ros2lite.qos import (
    add_qos_arguments,
    has_policy_overrides,
    publisher_qos,
    subscription_qos,
)
from ros2lite.ros_session import RosSession

DEFAULT_TRUNCATE_LENGTH = 128
DEFAULT_HZ_WINDOW = 10000
TYPE_WAIT_TIME = 3.5
PUBLISHER_WAIT_TIME = 1.0
ACK_TIMEOUT = 3.0


def positive_float(text):
    value = float(text)
    if value <= 0:
        raise ValueError(f'{text} is not positive')
    return value


def nonnegative_int(text):
    value = int(text)
    if value < 0:
        raise ValueError(f'{text} is negative')
    return value


def add_sub_verbs(subparsers):
    parser = subparsers.add_parser('list', help='Output a list of available topics')
    parser.add_argument('-t', '--show-types', action='store_true',
                        help='Additionally show the topic type')
    parser.add_argument('-c', '--count-topics', action='store_true',
                        help='Only display the number of topics discovered')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='Consider hidden topics as well')
    parser.add_argument('-v', '--verbose', action='store_true',
                        help='List full details about each topic')
    add_spin_time_argument(parser)
    parser.set_defaults(main=list_topics)

    parser = subparsers.add_parser('info', help='Print information about a topic')
    parser.add_argument('topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    parser.add_argument('-v', '--verbose', action='store_true',
                        help='Prints detailed information like the node name, node namespace, '
                             'topic type, GUID and QoS Profile of the publishers and '
                             'subscribers to this topic')
    add_spin_time_argument(parser)
    parser.set_defaults(main=topic_info)

    parser = subparsers.add_parser('type', help='Print a topic\'s type')
    parser.add_argument('topic_name', help="Name of the ROS topic to get type (e.g. '/chatter')")
    add_spin_time_argument(parser)
    parser.set_defaults(main=topic_type)

    parser = subparsers.add_parser(
        'find', help='Output a list of available topics of a given type')
    parser.add_argument(
        'topic_type', help="Name of the ROS topic type (e.g. 'std_msgs/msg/String')")
    parser.add_argument('-c', '--count-topics', action='store_true',
                        help='Only display the number of topics discovered')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='Consider hidden topics as well')
    add_spin_time_argument(parser)
    parser.set_defaults(main=find_topics)

    parser = subparsers.add_parser('echo', help='Output messages from a topic')
    parser.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument('message_type', nargs='?',
                        help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    add_qos_arguments(parser, 'subscribe', 'sensor_data, adapted to the publishers')
    parser.add_argument('--csv', action='store_true',
                        help='Output all recursive fields separated by commas')
    parser.add_argument('--field', default=None,
                        help="Echo a selected field of a message; use '.' to select sub-fields "
                             "(e.g. 'pose.pose.position')")
    parser.add_argument('--full-length', '-f', action='store_true',
                        help='Output all elements for arrays, bytes and strings, instead of '
                             "truncating them after '--truncate-length' elements")
    parser.add_argument('--truncate-length', '-l', type=nonnegative_int,
                        default=DEFAULT_TRUNCATE_LENGTH,
                        help='The length to truncate arrays, bytes, and string to '
                             '(default: %(default)s)')
    parser.add_argument('--no-arr', action='store_true',
                        help="Don't print array fields of messages")
    parser.add_argument('--no-str', action='store_true',
                        help="Don't print string fields of messages")
    parser.add_argument('--flow-style', action='store_true',
                        help='Print collections in the flow style')
    parser.add_argument('--filter', dest='filter_expr',
                        help='Python expression to filter messages that are printed; it can '
                             'use Python builtins and m (the message)')
    parser.add_argument('--once', action='store_true',
                        help='Print the first message received and then exit')
    parser.add_argument('--timeout', metavar='N', type=positive_float, default=None,
                        help='Exit after N seconds (also while waiting for the topic)')
    parser.set_defaults(main=echo)

    parser = subparsers.add_parser('hz', help='Print the average publishing rate to screen')
    parser.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument('--window', '-w', dest='window_size', type=int, default=DEFAULT_HZ_WINDOW,
                        help='Window size, in # of messages, for calculating rate '
                             '(default: %(default)s)')
    parser.add_argument('--filter', dest='filter_expr',
                        help='Only measure messages matching the specified Python expression '
                             '(using m, the message)')
    parser.add_argument('--wall-time', action='store_true',
                        help='Calculates rate using wall time (default: ROS time of the node)')
    parser.set_defaults(main=hz)

    parser = subparsers.add_parser('pub', help='Publish a message to a topic')
    parser.add_argument('topic_name', help="Name of the ROS topic to publish to (e.g. '/chatter')")
    parser.add_argument('message_type', help="Type of the ROS message (e.g. 'std_msgs/String')")
    parser.add_argument('values', nargs='?', default='{}',
                        help="Values to fill the message with in YAML format (e.g. 'data: Hello "
                             "World'), otherwise the message is published with default values")
    parser.add_argument('-r', '--rate', metavar='N', type=positive_float, default=1.0,
                        help='Publishing rate in Hz (default: 1)')
    parser.add_argument('-p', '--print', dest='print_nth', metavar='N', type=int, default=1,
                        help='Only print every N-th published message (default: 1)')
    group = parser.add_mutually_exclusive_group()
    group.add_argument('-1', '--once', action='store_true', help='Publish one message and exit')
    group.add_argument('-t', '--times', type=nonnegative_int, default=0,
                       help='Publish this number of times and then exit')
    parser.add_argument('-w', '--wait-matching-subscriptions', type=nonnegative_int, default=None,
                        help='Wait until finding the specified number of matching subscriptions. '
                             'Defaults to 1 when using "-1"/"--once"/"--times", otherwise 0.')
    parser.add_argument('--max-wait-time-secs', type=positive_float, default=None,
                        help='Give up waiting for matching subscriptions after N seconds')
    parser.add_argument('--keep-alive', metavar='N', type=positive_float, default=0.1,
                        help='Keep publishing node alive for N seconds after the last msg '
                             '(default: 0.1)')
    parser.add_argument('-n', '--node-name', help='Name of the created publishing node')
    add_qos_arguments(parser, 'publish', 'reliable, transient_local, depth 1')
    parser.set_defaults(main=pub)


# ---------------------------------------------------------------------------------------------
# graph queries


def list_topics(args):
    with RosSession() as ros:
        settle_discovery(ros, args.spin_time)
        node = ros.node
        topics = filter_hidden(node.get_topic_names_and_types(), args.include_hidden_topics)
        if args.count_topics:
            print(len(topics))
        elif args.verbose:
            _print_verbose_list('Published topics:', 'publisher', topics, node.count_publishers)
            _print_verbose_list(
                'Subscribed topics:', 'subscriber', topics, node.count_subscribers)
        else:
            for name, types in topics:
                print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _print_verbose_list(title, noun, topics, count):
    print(title)
    for name, types in topics:
        number = count(name)
        if number:
            print(f" * {name} [{', '.join(types)}] {number} {noun}{'s' if number > 1 else ''}")
    print()


def topic_info(args):
    topic_name = absolute_name(args.topic_name)
    with RosSession() as ros:
        wait_for_entity(ros, lambda: topic_types(ros.node, topic_name), args.spin_time)
        settle_discovery(ros, args.spin_time)
        node = ros.node
        types = topic_types(node, topic_name)
        if not types:
            return f"Unknown topic '{topic_name}'"
        line_end = '\n\n' if args.verbose else '\n'
        print(f'Type: {types[0] if len(types) == 1 else types}', end=line_end)
        print(f'Publisher count: {node.count_publishers(topic_name)}', end=line_end)
        if args.verbose:
            for info in node.get_publishers_info_by_topic(topic_name):
                print(info, end=line_end)
        print(f'Subscription count: {node.count_subscribers(topic_name)}', end=line_end)
        if args.verbose:
            for info in node.get_subscriptions_info_by_topic(topic_name):
                print(info, end=line_end)
    return 0


def topic_type(args):
    topic_name = absolute_name(args.topic_name)
    return print_entity_types(lambda node: topic_types(node, topic_name), args.spin_time)


def find_topics(args):
    return print_entities_of_type(lambda node: node.get_topic_names_and_types(),
                                  args.topic_type, args.include_hidden_topics,
                                  args.count_topics, args.spin_time)


def _wait_for_topic_type(ros, topic_name):
    """The single type of a topic, waiting for it to be discovered (like ros2cli)."""
    types = ros.wait_for(lambda: topic_types(ros.node, topic_name), timeout_sec=TYPE_WAIT_TIME)
    if not types:
        print(f'WARNING: topic [{topic_name}] does not appear to be published yet')
        types = ros.wait_for(lambda: topic_types(ros.node, topic_name))
    if not types:
        return None
    if len(types) > 1:
        raise RuntimeError(
            f"Cannot subscribe to topic '{topic_name}', as it contains more than one type: "
            f"[{', '.join(types)}]")
    return types[0]


def _expression_filter(expression):
    if not expression:
        return None
    code = compile(expression, '<filter>', 'eval')

    def matches(m):
        return eval(code, {}, {'m': m})
    return matches


# ---------------------------------------------------------------------------------------------
# echo


def _field_path(text):
    if text is None:
        return None
    parts = [part for part in text.split('.') if part]
    if not parts:
        raise RuntimeError(f"Invalid field value '{text}'")
    return parts


def _select_field(msg, path, text):
    for part in path or ():
        try:
            msg = getattr(msg, part)
        except AttributeError as exc:
            raise RuntimeError(f"Invalid field '{text}': {exc}") from exc
    return msg


def format_echo(submsg, args):
    """Text printed for one received message (or selected field), including the '---'."""
    truncate = None if args.full_length else args.truncate_length
    if not is_message(submsg):
        return f'{submsg}\n---\n'
    if args.csv:
        return message_to_csv(submsg, truncate_length=truncate, no_arr=args.no_arr,
                              no_str=args.no_str) + '\n'
    return message_to_yaml(submsg, truncate_length=truncate, no_arr=args.no_arr,
                           no_str=args.no_str, flow_style=args.flow_style) + '---\n'


def echo(args):
    topic_name = absolute_name(args.topic_name)
    fields = _field_path(args.field)
    matches = _expression_filter(args.filter_expr)
    msg_class = get_message_class(args.message_type) if args.message_type else None
    if msg_class is not None and fields:
        _select_field(msg_class(), fields, args.field)

    with RosSession() as ros:
        if args.timeout is not None:
            ros.set_timeout(args.timeout)
        if msg_class is None:
            type_name = _wait_for_topic_type(ros, topic_name)
            if type_name is None:
                return 0
            msg_class = get_message_class(type_name)
            if fields:
                _select_field(msg_class(), fields, args.field)
        # Give discovery a moment so that the QoS can match latched or best-effort publishers.
        ros.wait_for(lambda: ros.node.get_publishers_info_by_topic(topic_name),
                     timeout_sec=PUBLISHER_WAIT_TIME)

        def on_message(msg):
            submsg = _select_field(msg, fields, args.field)
            if matches is not None and not matches(submsg):
                return
            print(format_echo(submsg, args), end='')
            if args.once:
                ros.stop()

        EchoSubscription(ros, msg_class, topic_name, args, on_message)
        ros.spin_forever()
    return 0


class EchoSubscription:
    """The echo subscription; until the first message it follows the publishers' QoS.

    A publisher discovered only after subscribing (slow discovery) may be transient
    local (its latched sample would be missed) or reliable-only: while nothing has been
    received, the subscription is re-created whenever the publisher-compatible QoS
    changes.  Explicit --qos-* policies switch this off.
    """

    ADAPT_PERIOD = 0.5

    def __init__(self, ros, msg_class, topic_name, args, callback):
        self.ros = ros
        self.msg_class = msg_class
        self.topic_name = topic_name
        self.args = args
        self.callback = callback
        self.received = False
        self.qos = subscription_qos(ros.node, topic_name, args)
        self.subscription = self._create()
        self.timer = None
        if not has_policy_overrides(args):
            self.timer = ros.node.create_timer(self.ADAPT_PERIOD, self._adapt)

    def _create(self):
        return self.ros.node.create_subscription(
            self.msg_class, self.topic_name, self._on_message, self.qos)

    def _on_message(self, msg):
        self.received = True
        self.callback(msg)

    def _adapt(self):
        if self.received:
            self.ros.node.destroy_timer(self.timer)
            return
        qos = subscription_qos(self.ros.node, self.topic_name, self.args)
        if (qos.reliability, qos.durability) != (self.qos.reliability, self.qos.durability):
            self.ros.node.destroy_subscription(self.subscription)
            self.qos = qos
            self.subscription = self._create()


# ---------------------------------------------------------------------------------------------
# hz


class RateMonitor:
    """Receive-time statistics over a sliding window, computed as ros2cli's ``topic hz``."""

    def __init__(self, window_size=DEFAULT_HZ_WINDOW):
        self.window_size = max(1, window_size)
        self.lock = threading.Lock()
        self.msg_t0 = -1
        self.msg_tn = 0
        self.times = []
        self.last_printed_tn = 0

    def tick(self, now_ns):
        with self.lock:
            if self.msg_t0 < 0 or self.msg_t0 > now_ns:
                self.msg_t0 = now_ns
                self.msg_tn = now_ns
                self.times = []
            else:
                self.times.append(now_ns - self.msg_tn)
                self.msg_tn = now_ns
            if len(self.times) > self.window_size:
                self.times.pop(0)

    def statistics(self):
        """(rate_hz, min_s, max_s, std_dev_s, window) once per second of new data, else None."""
        with self.lock:
            if not self.times:
                return None
            if self.last_printed_tn == 0:
                self.last_printed_tn = self.msg_tn
                return None
            if self.msg_tn < self.last_printed_tn + 1e9:
                return None
            n = len(self.times)
            mean = sum(self.times) / n
            rate = 1.0 / mean if mean > 0 else 0.0
            std_dev = math.sqrt(sum((x - mean) ** 2 for x in self.times) / n)
            self.last_printed_tn = self.msg_tn
            return rate * 1e9, min(self.times) * 1e-9, max(self.times) * 1e-9, std_dev * 1e-9, n


def format_rate(statistics):
    rate, min_delta, max_delta, std_dev, window = statistics
    return (f'average rate: {rate:.3f}\n\tmin: {min_delta:.3f}s max: {max_delta:.3f}s '
            f'std dev: {std_dev:.5f}s window: {window}')


def hz(args):
    from rclpy.clock import Clock, ClockType
    from rclpy.qos import qos_profile_sensor_data

    topic_name = absolute_name(args.topic_name)
    matches = _expression_filter(args.filter_expr)
    monitor = RateMonitor(args.window_size)
    with RosSession() as ros:
        type_name = _wait_for_topic_type(ros, topic_name)
        if type_name is None:
            return 0
        msg_class = get_message_class(type_name)
        clock = Clock(clock_type=ClockType.STEADY_TIME) if args.wall_time else ros.node.get_clock()

        def on_message(msg):
            if matches is not None and not matches(msg):
                return
            monitor.tick(clock.now().nanoseconds)

        def report():
            statistics = monitor.statistics()
            if statistics is not None:
                print(format_rate(statistics))

        ros.node.create_subscription(
            msg_class, topic_name, on_message, qos_profile_sensor_data, raw=matches is None)
        ros.node.create_timer(1.0, report)
        ros.spin_forever()
    return 0


# ---------------------------------------------------------------------------------------------
# pub


def pub(args):
    from rclpy.duration import Duration

    msg_class = get_message_class(args.message_type)
    # Validate the values before touching the graph (clear error, no node created).
    try:
        msg, stamper = message_from_yaml(msg_class, args.values, allow_stamps=True)
    except ValueError as exc:
        return f'Failed to populate field: {exc}'
    times = 1 if args.once else args.times
    wait_matching = args.wait_matching_subscriptions
    if wait_matching is None:
        wait_matching = int(times != 0)
    qos = publisher_qos(args)
    topic_name = args.topic_name

    with RosSession(args.node_name) as ros:
        publisher = ros.node.create_publisher(msg_class, topic_name, qos)
        if wait_matching:
            result = _wait_for_subscriptions(ros, publisher, wait_matching,
                                             args.max_wait_time_secs)
            if result is not None:
                return result
        print('publisher: beginning loop')
        count = 0

        def publish_once():
            nonlocal count
            if stamper:
                stamper(ros.node.get_clock().now().to_msg())
            count += 1
            if args.print_nth and count % args.print_nth == 0:
                print(f'publishing #{count}: {msg!r}\n')
            publisher.publish(msg)
            if times and count >= times:
                ros.stop()

        publish_once()
        if times != 1:
            timer = ros.node.create_timer(1.0 / args.rate, publish_once)
            ros.spin_forever()
            ros.node.destroy_timer(timer)
        # Give the last message some time to reach the wire before exiting.
        ros.spin_for(args.keep_alive)
        # Unlike ros2cli, also wait (bounded) for reliable subscribers to acknowledge it: with
        # slow discovery a subscriber may only learn about this publisher after the send.
        ros.wait_for(lambda: publisher.wait_for_all_acked(Duration(seconds=0)),
                     timeout_sec=ACK_TIMEOUT)
    return 0


def _wait_for_subscriptions(ros, publisher, wanted, max_wait):
    state = {'checks': 0}

    def enough():
        if publisher.get_subscription_count() >= wanted:
            return True
        if state['checks'] % 10 == 0:
            print(f'Waiting for at least {wanted} matching subscription(s)...')
        state['checks'] += 1
        return False

    if ros.wait_for(enough, timeout_sec=max_wait, period=0.1):
        return None
    return (f'Timed out waiting for subscribers: Expected {wanted} subscribers but only got '
            f'{publisher.get_subscription_count()} subscribers')
