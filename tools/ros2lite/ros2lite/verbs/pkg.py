"""ros2 pkg prefix | list | executables (ament index only)."""

import os

from ament_index_python import get_package_share_directory

from ros2lite.package_executables import (
    PackageNotFound,
    all_packages,
    executable_paths,
    package_prefix,
)


def add_sub_verbs(subparsers):
    parser = subparsers.add_parser('prefix', help='Output the prefix path of a package')
    parser.add_argument('package_name', help='The package name')
    parser.add_argument('--share', action='store_true',
                        help='Show share directory for the package')
    parser.set_defaults(main=prefix)

    parser = subparsers.add_parser('list', help='Output a list of available packages')
    parser.set_defaults(main=list_packages)

    parser = subparsers.add_parser('executables', help='Output a list of package specific '
                                                       'executables')
    parser.add_argument('package_name', nargs='?', help='The package name')
    parser.add_argument('--full-path', action='store_true',
                        help='Show the full path of each executable')
    parser.set_defaults(main=executables)


def prefix(args):
    try:
        path = package_prefix(args.package_name)
    except PackageNotFound:
        return 'Package not found'
    if args.share:
        path = get_package_share_directory(args.package_name, print_warning=False)
    print(path)
    return 0


def list_packages(args):
    for name in all_packages():
        print(name)
    return 0


def executables(args):
    packages = [args.package_name] if args.package_name else list(all_packages())
    for package in packages:
        try:
            paths = executable_paths(package)
        except PackageNotFound:
            return 'Package not found'
        for path in paths:
            print(path if args.full_path else f'{package} {os.path.basename(path)}')
    return 0
