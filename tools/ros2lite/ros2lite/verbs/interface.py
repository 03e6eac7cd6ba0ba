"""ros2 interface show | list | packages | package (no graph access, ament index only)."""

import sys

from ros2lite.interface_text import render_interface
from ros2lite.interface_types import all_interfaces, get_interface_packages, get_package_interfaces

SECTION_TITLES = (('msg', 'Messages'), ('srv', 'Services'), ('action', 'Actions'))


def add_sub_verbs(subparsers):
    parser = subparsers.add_parser('show', help='Output the interface definition')
    comments = parser.add_mutually_exclusive_group()
    comments.add_argument('--all-comments', action='store_true',
                          help='Show all comments, including for nested interface definitions')
    comments.add_argument('--no-comments', action='store_true',
                          help='Show no comments or whitespace')
    parser.add_argument('type', help="Show an interface definition (e.g. "
                                     "'std_msgs/msg/String'); '-' reads it from stdin")
    parser.set_defaults(main=show)

    parser = subparsers.add_parser('list', help='List all interface types available')
    parser.add_argument('-m', '--only-msgs', action='store_true',
                        help='Print out only the messages')
    parser.add_argument('-s', '--only-srvs', action='store_true',
                        help='Print out only the services')
    parser.add_argument('-a', '--only-actions', action='store_true',
                        help='Print out only the actions')
    parser.set_defaults(main=list_interfaces)

    parser = subparsers.add_parser('packages', help='Output a list of packages that provide '
                                                    'interfaces')
    parser.add_argument('-m', '--only-msgs', action='store_true',
                        help='Only list packages that generate messages')
    parser.add_argument('-s', '--only-srvs', action='store_true',
                        help='Only list packages that generate services')
    parser.add_argument('-a', '--only-actions', action='store_true',
                        help='Only list packages that generate actions')
    parser.set_defaults(main=list_packages)

    parser = subparsers.add_parser('package', help='Output a list of available interface types '
                                                   'within one package')
    parser.add_argument('package_name', help='Name of the ROS package (e.g. std_msgs)')
    parser.set_defaults(main=list_package)


def _wanted_kinds(args):
    kinds = [kind for kind, flag in (('msg', args.only_msgs), ('srv', args.only_srvs),
                                     ('action', args.only_actions)) if flag]
    return kinds or ['msg', 'srv', 'action']


def show(args):
    type_string = args.type
    if type_string == '-':
        if sys.stdin.isatty():
            return 'expected stdin pipe'
        type_string = sys.stdin.readline().strip()
    print(render_interface(type_string, all_comments=args.all_comments,
                           no_comments=args.no_comments))
    return 0


def list_interfaces(args):
    interfaces = all_interfaces()
    wanted = _wanted_kinds(args)
    for kind, title in SECTION_TITLES:
        if kind in wanted:
            print(f'{title}:')
            for name in sorted(interfaces[kind]):
                print(f'    {name}')
    return 0


def list_packages(args):
    wanted = _wanted_kinds(args)
    for package in get_interface_packages():
        interfaces = get_package_interfaces(package)
        if any(interfaces[kind] for kind in wanted):
            print(package)
    return 0


def list_package(args):
    interfaces = get_package_interfaces(args.package_name)
    for kind, _ in SECTION_TITLES:
        for name in interfaces[kind]:
            print(f'{args.package_name}/{kind}/{name}')
    return 0
