"""CLI behaviour that needs no DDS: argument handling, run, interface show, graph helpers."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from ros2lite import cli
from ros2lite.graph import derive_actions
from ros2lite.interface_text import render_interface
from ros2lite.interface_types import (
    InterfaceTypeError,
    get_action_class,
    get_interface_path,
    get_message_class,
    get_service_class,
    resolve_interface_name,
)
from ros2lite.qos import compatible_qos_for_publishers
from ros2lite.verbs import VERBS
from ros2lite.verbs.topic import RateMonitor, format_rate

REPO_ROOT = Path(__file__).resolve().parents[3]
ROS2 = REPO_ROOT / 'scripts' / 'bin' / 'ros2'
TIMEOUT = 20

HEADER_SHOW = """\
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp
\tint32 sec
\tuint32 nanosec

# Transform frame with which this data is associated.
string frame_id"""


def ros2(*args, env=None):
    """Run scripts/bin/ros2 as a user would, with the venv's python3 first on PATH."""
    run_env = dict(os.environ if env is None else env)
    run_env['PATH'] = os.path.dirname(sys.executable) + os.pathsep + run_env.get('PATH', '')
    return subprocess.run([str(ROS2), *args], capture_output=True, text=True, env=run_env,
                          timeout=TIMEOUT)


# --- command line ---------------------------------------------------------------------------


@pytest.mark.parametrize('argv, shown', [
    (['launch', 'pkg', 'file.launch.py'], 'launch'),
    (['bag', 'record', '-a'], 'bag'),
    (['param', 'get', '/node', 'x'], 'param'),
    (['doctor'], 'doctor'),
    (['topic', 'bw', '/chatter'], 'topic bw'),
    (['service', 'echo', '/srv'], 'service echo'),
    (['action', 'info', '/fibonacci'], 'action info'),
])
def test_unsupported_verbs_exit_2_with_a_clear_message(argv, shown, capsys):
    assert cli.main(argv) == cli.EXIT_UNSUPPORTED
    err = capsys.readouterr().err
    assert err.strip() == (
        f"ros2: '{shown}' needs the full ros2cli (not installed: this is the project's "
        'lightweight ros2 command; see README)')


def test_help_lists_the_supported_verbs():
    result = ros2('--help')
    assert result.returncode == 0, result.stderr
    for verb, (description, _) in VERBS.items():
        assert f'{verb}' in result.stdout and description in result.stdout
    assert 'full ros2cli' in result.stdout


@pytest.mark.parametrize('verb', sorted(VERBS))
def test_registered_sub_verbs_match_the_verb_table(verb):
    parser = cli.build_parser(verb)
    sub_verbs = VERBS[verb][1]
    verb_parser = parser._subparsers._group_actions[0].choices[verb]
    if sub_verbs is None:
        assert verb_parser._subparsers is None
    else:
        registered = verb_parser._subparsers._group_actions[0].choices
        assert sorted(registered) == sorted(sub_verbs)


def test_launcher_works_from_any_directory_and_through_a_symlink(tmp_path):
    link = tmp_path / 'ros2'
    link.symlink_to(ROS2)
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ['PATH'])
    env.pop('PYTHONPATH', None)
    result = subprocess.run([str(link), 'interface', 'show', 'std_msgs/msg/Header'],
                            capture_output=True, text=True, cwd=tmp_path, env=env,
                            timeout=TIMEOUT)
    assert result.returncode == 0, result.stderr
    assert result.stdout == HEADER_SHOW + '\n'


# --- ros2 run -------------------------------------------------------------------------------


@pytest.fixture
def fake_prefix(tmp_path):
    """A colcon-style install prefix with package 'fake_pkg' and executable 'talker'."""
    prefix = tmp_path / 'install' / 'fake_pkg'
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True)
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'fake_pkg').touch()
    lib = prefix / 'lib' / 'fake_pkg'
    lib.mkdir(parents=True)
    script = lib / 'talker'
    script.write_text(
        '#!/bin/sh\necho "talker pid=$$"; for a in "$@"; do echo "[$a]"; done\n')
    script.chmod(0o755)
    (lib / 'not_executable').write_text('data')
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = f"{prefix}{os.pathsep}{os.environ['AMENT_PREFIX_PATH']}"
    return env


def test_run_execs_the_package_executable_with_all_arguments(fake_prefix):
    env = dict(fake_prefix)
    env['PATH'] = os.path.dirname(sys.executable) + os.pathsep + env['PATH']
    process = subprocess.Popen(
        [str(ROS2), 'run', 'fake_pkg', 'talker', 'one', '--flag', '--ros-args', '-p',
         'rate:=5.0', '-r', '__node:=speaker'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    out, err = process.communicate(timeout=TIMEOUT)
    assert process.returncode == 0, err
    lines = out.splitlines()
    # The launcher and ros2lite exec (no child process): the executable keeps the pid.
    assert lines[0] == f'talker pid={process.pid}'
    assert lines[1:] == ['[one]', '[--flag]', '[--ros-args]', '[-p]', '[rate:=5.0]', '[-r]',
                         '[__node:=speaker]']


def test_run_with_a_prefix_command(fake_prefix):
    result = ros2('run', '--prefix', 'env RUN_PREFIX_SEEN=1', 'fake_pkg', 'talker', 'x',
                  env=fake_prefix)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[1:] == ['[x]']


def test_run_reports_unknown_package_and_executable(fake_prefix):
    missing_package = ros2('run', 'no_such_pkg', 'talker', env=fake_prefix)
    assert missing_package.returncode == 1
    assert missing_package.stderr.strip() == "Package 'no_such_pkg' not found"
    missing_exe = ros2('run', 'fake_pkg', 'not_executable', env=fake_prefix)
    assert missing_exe.returncode == 1
    assert missing_exe.stderr.strip() == 'No executable found'


def test_pkg_prefix_and_executables(fake_prefix):
    result = ros2('pkg', 'executables', 'fake_pkg', env=fake_prefix)
    assert result.stdout.splitlines() == ['fake_pkg talker']
    prefix = ros2('pkg', 'prefix', 'fake_pkg', env=fake_prefix)
    assert prefix.stdout.strip().endswith(os.path.join('install', 'fake_pkg'))


# --- interfaces -----------------------------------------------------------------------------


def test_interface_show_header_matches_ros2cli():
    assert render_interface('std_msgs/msg/Header') == HEADER_SHOW


def test_interface_show_expands_nested_types_without_their_comments():
    text = render_interface('geometry_msgs/msg/PoseStamped')
    assert text.splitlines()[2:8] == [
        'std_msgs/Header header',
        '\tbuiltin_interfaces/Time stamp',
        '\t\tint32 sec',
        '\t\tuint32 nanosec',
        '\tstring frame_id',
        'Pose pose',
    ]
    assert '\t\tfloat64 w 1' in text.splitlines()


def test_interface_show_service_and_comment_options():
    assert render_interface('std_srvs/srv/Trigger') == (
        '---\n'
        'bool success   # indicate successful run of triggered service\n'
        'string message # informational, e.g. for error messages')
    assert render_interface('std_srvs/srv/Trigger', no_comments=True) == (
        '---\nbool success\nstring message')
    all_comments = render_interface('std_msgs/msg/Header', all_comments=True)
    assert '\t# The seconds component, valid over all int32 values.' in all_comments


def test_interface_names_and_paths():
    assert resolve_interface_name('std_srvs/Trigger') == 'std_srvs/srv/Trigger'
    assert resolve_interface_name('std_msgs/String') == 'std_msgs/msg/String'
    assert get_interface_path('std_msgs/msg/Header').endswith('share/std_msgs/msg/Header.msg')
    with pytest.raises(InterfaceTypeError, match="Unknown package 'nope_msgs'"):
        get_interface_path('nope_msgs/msg/X')
    with pytest.raises(InterfaceTypeError, match='Could not find'):
        get_interface_path('std_msgs/msg/Nope')


def test_type_strings_resolve_to_classes():
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    assert get_message_class('std_msgs/msg/String') is String
    assert get_message_class('std_msgs/String') is String
    assert get_service_class('std_srvs/srv/Trigger') is Trigger
    assert get_service_class('std_srvs/Trigger') is Trigger
    with pytest.raises(InterfaceTypeError, match='a msg type is expected'):
        get_message_class('std_srvs/srv/Trigger')
    with pytest.raises(InterfaceTypeError, match='no Python module'):
        get_message_class('nope_msgs/msg/X')
    with pytest.raises(InterfaceTypeError, match="has no 'Nope'"):
        get_message_class('std_msgs/msg/Nope')
    with pytest.raises(InterfaceTypeError, match='Invalid interface type'):
        get_message_class('String')
    with pytest.raises(InterfaceTypeError):
        get_action_class('std_msgs/action/Nope')


def test_interface_show_reports_unknown_types_on_stderr():
    result = ros2('interface', 'show', 'std_msgs/msg/Nope')
    assert result.returncode == 1
    assert 'Could not find' in result.stderr and result.stdout == ''


# --- graph helpers --------------------------------------------------------------------------


def test_actions_are_derived_from_their_hidden_services_and_topics():
    services = [
        ('/arm/move/_action/send_goal', ['ubot_msgs/action/Move_SendGoal']),
        ('/arm/move/_action/get_result', ['ubot_msgs/action/Move_GetResult']),
        ('/arm/move/_action/cancel_goal', ['action_msgs/srv/CancelGoal']),
        ('/trigger', ['std_srvs/srv/Trigger']),
    ]
    topics = [
        ('/arm/move/_action/feedback', ['ubot_msgs/action/Move_FeedbackMessage']),
        ('/arm/move/_action/status', ['action_msgs/msg/GoalStatusArray']),
        ('/grip/_action/feedback', ['ubot_msgs/action/Grip_FeedbackMessage']),
        ('/chatter', ['std_msgs/msg/String']),
    ]
    assert derive_actions(topics, services) == [
        ('/arm/move', ['ubot_msgs/action/Move']),
        ('/grip', ['ubot_msgs/action/Grip']),
    ]


def test_subscription_qos_follows_the_publishers():
    reliable = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
    best_effort = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.BEST_EFFORT)
    latched = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    chosen = compatible_qos_for_publishers([reliable, best_effort])
    assert chosen.reliability == QoSReliabilityPolicy.BEST_EFFORT
    assert chosen.durability == QoSDurabilityPolicy.VOLATILE
    chosen = compatible_qos_for_publishers([latched, latched])
    assert chosen.reliability == QoSReliabilityPolicy.RELIABLE
    assert chosen.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL
    chosen = compatible_qos_for_publishers([latched, reliable])
    assert chosen.durability == QoSDurabilityPolicy.VOLATILE


def test_rate_monitor_reports_like_ros2cli():
    monitor = RateMonitor(window_size=100)
    for i in range(41):                      # 20 Hz for 2 s, one message 10 ms late
        monitor.tick(1_000_000_000 + i * 50_000_000 + (10_000_000 if i == 20 else 0))
        if i == 1:
            assert monitor.statistics() is None   # first call only starts the clock
    rate, min_delta, max_delta, std_dev, window = monitor.statistics()
    assert window == 40
    assert rate == pytest.approx(20.0)
    assert (min_delta, max_delta) == pytest.approx((0.04, 0.06))
    assert format_rate((rate, min_delta, max_delta, std_dev, window)) == (
        'average rate: 20.000\n\tmin: 0.040s max: 0.060s std dev: 0.00224s window: 40')
    assert monitor.statistics() is None       # nothing new within the last second


def test_pub_with_an_unknown_field_fails_before_touching_the_graph():
    result = ros2('topic', 'pub', '--once', '/chatter', 'std_msgs/msg/String', '{dta: 1}')
    assert result.returncode == 1
    assert result.stderr.strip() == (
        "Failed to populate field: Unknown field 'dta' for std_msgs/msg/String (fields: data)")
    assert result.stdout == ''


def test_service_call_with_an_unknown_request_field():
    result = ros2('service', 'call', '/srv', 'std_srvs/srv/SetBool', '{value: true}')
    assert result.returncode == 1
    assert "Unknown field 'value' for std_srvs/srv/SetBool_Request" in result.stderr
