"""ros2 node list | info."""

from ros2lite.graph import (
    add_spin_time_argument,
    filter_hidden,
    settle_discovery,
    wait_for_entity,
)
from ros2lite.ros_session import RosSession


def add_sub_verbs(subparsers):
    parser = subparsers.add_parser('list', help='Output a list of available nodes')
    parser.add_argument('-a', '--all', action='store_true',
                        help='Display all nodes even hidden ones')
    parser.add_argument('-c', '--count-nodes', action='store_true',
                        help='Only display the number of nodes discovered')
    add_spin_time_argument(parser)
    parser.set_defaults(main=list_nodes)

    parser = subparsers.add_parser('info', help='Output information about a node')
    parser.add_argument('node_name', help='Fully qualified node name to request information '
                                          'with Subscribers, Publishers, Services, and Actions')
    parser.add_argument('--include-hidden', action='store_true',
                        help='Display hidden topics, services, and actions as well')
    add_spin_time_argument(parser)
    parser.set_defaults(main=node_info)


def full_node_name(name, namespace):
    return namespace.rstrip('/') + '/' + name


def is_hidden_node(name):
    return name.startswith('_')


def node_names(node, include_hidden):
    names = sorted(
        full_node_name(name, namespace)
        for name, namespace in node.get_node_names_and_namespaces()
        if include_hidden or not is_hidden_node(name))
    return names


def list_nodes(args):
    with RosSession() as ros:
        settle_discovery(ros, args.spin_time)
        names = node_names(ros.node, args.all)
    if args.count_nodes:
        print(len(names))
    else:
        for name in names:
            print(name)
    return 0


def _split_node_name(full_name):
    if not full_name.startswith('/'):
        full_name = '/' + full_name
    namespace, _, name = full_name.rpartition('/')
    return name, namespace or '/'


def _print_names_and_types(title, names_and_types):
    print(f'  {title}:')
    for name, types in names_and_types:
        print(f"    {name}: {', '.join(types)}")


def node_info(args):
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )

    name, namespace = _split_node_name(args.node_name)
    full_name = full_node_name(name, namespace)
    with RosSession() as ros:
        node = ros.node

        def matching():
            return [entry for entry in node.get_node_names_and_namespaces()
                    if full_node_name(*entry) == full_name]

        wait_for_entity(ros, matching, args.spin_time)
        settle_discovery(ros, args.spin_time)
        count = len(matching())
        if count == 0:
            return f"Unable to find node '{args.node_name}'"
        if count > 1:
            print(f'There are {count} nodes in the graph with the exact name "{full_name}". '
                  'You are seeing information about only one of them.')
        hidden = args.include_hidden
        sections = [
            ('Subscribers', node.get_subscriber_names_and_types_by_node(name, namespace)),
            ('Publishers', node.get_publisher_names_and_types_by_node(name, namespace)),
            ('Service Servers', node.get_service_names_and_types_by_node(name, namespace)),
            ('Service Clients', node.get_client_names_and_types_by_node(name, namespace)),
            ('Action Servers',
             get_action_server_names_and_types_by_node(node, name, namespace)),
            ('Action Clients',
             get_action_client_names_and_types_by_node(node, name, namespace)),
        ]
    print(full_name)
    for title, names_and_types in sections:
        _print_names_and_types(title, sorted(filter_hidden(names_and_types, hidden)))
    return 0
