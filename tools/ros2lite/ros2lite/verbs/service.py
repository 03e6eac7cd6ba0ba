"""ros2 service list | type | find | call."""

import time

from ros2lite.graph import (
    absolute_name,
    add_spin_time_argument,
    filter_hidden,
    print_entities_of_type,
    print_entity_types,
    service_types,
    settle_discovery,
)
from ros2lite.interface_types import get_service_class
from ros2lite.message_yaml import message_from_yaml
from ros2lite.ros_session import RosSession

QUIET_SERVICE_WAIT = 0.5


def add_sub_verbs(subparsers):
    parser = subparsers.add_parser('list', help='Output a list of available services')
    parser.add_argument('-t', '--show-types', action='store_true',
                        help='Additionally show the service type')
    parser.add_argument('-c', '--count-services', action='store_true',
                        help='Only display the number of services discovered')
    parser.add_argument('--include-hidden-services', action='store_true',
                        help='Consider hidden services as well')
    add_spin_time_argument(parser)
    parser.set_defaults(main=list_services)

    parser = subparsers.add_parser('type', help="Output a service's type")
    parser.add_argument('service_name', help="Name of the ROS service (e.g. '/add_two_ints')")
    add_spin_time_argument(parser)
    parser.set_defaults(main=service_type)

    parser = subparsers.add_parser('find', help='Output a list of services of a given type')
    parser.add_argument('service_type', help="Name of the ROS service type "
                                             "(e.g. 'std_srvs/srv/Trigger')")
    parser.add_argument('-c', '--count-services', action='store_true',
                        help='Only display the number of services discovered')
    parser.add_argument('--include-hidden-services', action='store_true',
                        help='Consider hidden services as well')
    add_spin_time_argument(parser)
    parser.set_defaults(main=find_services)

    parser = subparsers.add_parser('call', help='Call a service')
    parser.add_argument('service_name', help="Name of the ROS service to call to "
                                             "(e.g. '/add_two_ints')")
    parser.add_argument('service_type', help="Type of the ROS service (e.g. 'std_srvs/srv/Empty')")
    parser.add_argument('values', nargs='?', default='{}',
                        help="Values to fill the service request with in YAML format "
                             "(e.g. '{a: 1, b: 2}'), otherwise the request has default values")
    parser.add_argument('-r', '--rate', metavar='N', type=float,
                        help='Repeat the call at a specific rate in Hz')
    parser.set_defaults(main=call)


def list_services(args):
    with RosSession() as ros:
        settle_discovery(ros, args.spin_time)
        services = filter_hidden(
            ros.node.get_service_names_and_types(), args.include_hidden_services)
    if args.count_services:
        print(len(services))
        return 0
    for name, types in services:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def service_type(args):
    name = absolute_name(args.service_name)
    return print_entity_types(lambda node: service_types(node, name), args.spin_time)


def find_services(args):
    return print_entities_of_type(lambda node: node.get_service_names_and_types(),
                                  args.service_type, args.include_hidden_services,
                                  args.count_services, args.spin_time)


def call(args):
    if args.rate is not None and args.rate <= 0:
        return 'rate must be greater than zero'
    period = None if args.rate is None else 1.0 / args.rate
    srv_class = get_service_class(args.service_type)
    try:
        request, _ = message_from_yaml(srv_class.Request, args.values)
    except ValueError as exc:
        return f'Failed to populate field: {exc}'

    with RosSession() as ros:
        client = ros.node.create_client(srv_class, args.service_name)
        if not ros.wait_for(client.service_is_ready, timeout_sec=QUIET_SERVICE_WAIT):
            print('waiting for service to become available...')
            ros.wait_for(client.service_is_ready, period=0.1)
        while True:
            print(f'requester: making request: {request!r}\n')
            started = time.monotonic()
            future = client.call_async(request)
            ros.spin_until(future)
            if future.result() is None:
                raise RuntimeError(f'Exception while calling service: {future.exception()!r}')
            print(f'response:\n{future.result()!r}\n')
            if period is None or not ros.ok():
                break
            ros.spin_for(started + period - time.monotonic())
    return 0
