"""ros2 run PKG EXE [args...]: exec <prefix>/lib/PKG/EXE with all remaining arguments."""

import argparse
import os
import shlex
import sys

from ros2lite.package_executables import MultipleExecutables, PackageNotFound, find_executable


def add_arguments(parser):
    parser.add_argument(
        '--prefix', metavar='PREFIX',
        help='Prefix command, which should go before the executable. Command must be wrapped '
             "in quotes if it contains spaces (e.g. --prefix 'gdb -ex run --args')")
    parser.add_argument('package_name', help='Name of the ROS package')
    parser.add_argument('executable_name', help='Name of the executable')
    parser.add_argument('argv', nargs=argparse.REMAINDER,
                        help='Pass arbitrary arguments to the executable '
                             '(including --ros-args ...)')
    parser.set_defaults(main=run)


def run(args):
    try:
        path = find_executable(args.package_name, args.executable_name)
    except (PackageNotFound, MultipleExecutables) as exc:
        return str(exc)
    if path is None:
        return 'No executable found'
    command = shlex.split(args.prefix) if args.prefix else []
    command += [path, *args.argv]
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        if args.prefix:
            os.execvp(command[0], command)
        os.execv(path, command)
    except OSError as exc:
        return f"Failed to execute '{command[0]}': {exc}"
