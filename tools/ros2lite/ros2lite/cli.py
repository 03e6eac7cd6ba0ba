"""Command line entry point: ``ros2 <verb> [<sub-verb>] ...`` with ros2cli's syntax.

The verb (and sub-verb) is checked against ``ros2lite.verbs.VERBS`` before anything
else, so that ros2cli commands this tool does not implement get a clear message (exit
status 2) and only the module of the requested verb is imported.
"""

import argparse
import importlib
import os
import sys

from ros2lite.verbs import VERBS

PROG = 'ros2'
EXIT_ERROR = 1
EXIT_UNSUPPORTED = 2
EXIT_INTERRUPTED = 130
UNSUPPORTED_MESSAGE = (
    "ros2: '{}' needs the full ros2cli (not installed: this is the project's lightweight "
    'ros2 command; see README)')
EPILOG = (
    'This is the project\'s lightweight ros2 command (ros2lite, tools/ros2lite/README.md).\n'
    'Other ros2cli commands (launch, bag, param, doctor, ...) need the full ros2cli.\n\n'
    'Call `ros2 <command> -h` for more detailed usage.')


def _peek_verb(argv):
    """(verb, sub_verb) as the first two non-option words (either may be None)."""
    words = [word for word in argv if not word.startswith('-')]
    verb = words[0] if words else None
    sub_verb = None
    if verb is not None:
        rest = argv[argv.index(verb) + 1:]
        following = [word for word in rest if not word.startswith('-')]
        sub_verb = following[0] if following else None
    return verb, sub_verb


def _top_parser():
    parser = argparse.ArgumentParser(
        prog=PROG, description='ros2 is an extensible command-line tool for ROS 2.',
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        '--use-python-default-buffering', action='store_true',
        help='Do not force line buffering of stdout (kept for ros2cli compatibility)')
    commands = parser.add_subparsers(title='Commands', dest='verb', metavar='<command>')
    return parser, commands


def build_parser(verb=None):
    """The argparse parser; only ``verb`` gets its real (sub-)arguments."""
    parser, commands = _top_parser()
    for name, (description, sub_verbs) in VERBS.items():
        verb_parser = commands.add_parser(name, help=description, description=description)
        if name != verb:
            continue
        module = importlib.import_module(f'ros2lite.verbs.{name}')
        if sub_verbs is None:
            module.add_arguments(verb_parser)
        else:
            sub_parsers = verb_parser.add_subparsers(
                title='Commands', dest='sub_verb', metavar='<command>')
            module.add_sub_verbs(sub_parsers)
            verb_parser.epilog = f'Call `ros2 {name} <command> -h` for more detailed usage.'
    return parser


def _use_venv_as_ament_prefix():
    """Without AMENT_PREFIX_PATH, use this interpreter's prefix if it is a ROS prefix."""
    if os.environ.get('AMENT_PREFIX_PATH'):
        return
    if os.path.isdir(os.path.join(sys.prefix, 'share', 'ament_index', 'resource_index')):
        os.environ['AMENT_PREFIX_PATH'] = sys.prefix


def _interrupt_types():
    rclpy_executors = sys.modules.get('rclpy.executors')
    if rclpy_executors is None:
        return (KeyboardInterrupt,)
    return (KeyboardInterrupt, rclpy_executors.ExternalShutdownException)


def _silence_stdout():
    """After a closed pipe (``ros2 topic echo ... | head``), drop further output."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    verb, sub_verb = _peek_verb(argv)
    top_level = argv[:argv.index(verb)] if verb is not None else argv
    if '--use-python-default-buffering' not in top_level and hasattr(sys.stdout, 'reconfigure'):
        sys.stdout.reconfigure(line_buffering=True)
    _use_venv_as_ament_prefix()

    if verb is not None and verb not in VERBS:
        print(UNSUPPORTED_MESSAGE.format(verb), file=sys.stderr)
        return EXIT_UNSUPPORTED
    if verb is not None:
        sub_verbs = VERBS[verb][1]
        if sub_verbs is not None and sub_verb is not None and sub_verb not in sub_verbs:
            print(UNSUPPORTED_MESSAGE.format(f'{verb} {sub_verb}'), file=sys.stderr)
            return EXIT_UNSUPPORTED

    try:
        parser = build_parser(verb)
    except ImportError as exc:
        print(f"ros2: cannot import '{exc.name}' with {sys.executable}; source the project "
              'environment (scripts/env.sh) so that python3 is the ROS 2 venv',
              file=sys.stderr)
        return EXIT_ERROR
    args = parser.parse_args(argv)
    if getattr(args, 'main', None) is None:
        if verb is None:
            parser.print_help()
        else:
            parser.parse_args([verb, '--help'])
        return 0

    try:
        result = args.main(args)
    except _interrupt_types():
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_ERROR
    except (RuntimeError, ValueError, LookupError) as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_ERROR
    if isinstance(result, str):
        print(result, file=sys.stderr)
        return EXIT_ERROR
    return result or 0
