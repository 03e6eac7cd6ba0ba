"""scripts/bin/ros2 against a live graph (graph_fixture.py) over DDS.

Everything runs in subprocesses on a private ROS_DOMAIN_ID with localhost-only
discovery; every subprocess has a timeout.
"""

import importlib
import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parents[2]
ROS2 = REPO_ROOT / 'scripts' / 'bin' / 'ros2'
FIXTURE = HERE / 'graph_fixture.py'
TIMEOUT = 20
READY_TIMEOUT = 15


def _private_domain_id():
    taken = os.environ.get('ROS_DOMAIN_ID')
    while True:
        domain_id = str(random.randint(100, 200))
        if domain_id != taken:
            return domain_id


ENV = dict(os.environ)
ENV.update({
    'ROS_DOMAIN_ID': _private_domain_id(),
    'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
    'PYTHONUNBUFFERED': '1',
    'PATH': os.path.dirname(sys.executable) + os.pathsep + os.environ.get('PATH', ''),
})


def installed_action_type():
    """Some 'pkg/action/Name' with working type support, or None (the wheels ship none)."""
    from ament_index_python import get_resource, get_resources
    from rclpy.type_support import check_for_type_support

    for package in sorted(get_resources('rosidl_interfaces')):
        content, _ = get_resource('rosidl_interfaces', package)
        for line in content.splitlines():
            if line.startswith('action/') and line.endswith('.action'):
                name = line[len('action/'):-len('.action')]
                try:
                    cls = getattr(importlib.import_module(f'{package}.action'), name)
                    check_for_type_support(cls)
                except Exception:
                    continue
                return f'{package}/action/{name}'
    return None


class Graph:
    """The fixture process; collects its stdout lines in a thread."""

    def __init__(self, action_type):
        self.action_type = action_type
        command = [sys.executable, str(FIXTURE)]
        if action_type:
            command += ['--action', action_type]
        self.process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=ENV)
        self.lines = []
        self._ready = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.process.stdout:
            self.lines.append(line.rstrip('\n'))
            if line.strip() == 'READY':
                self._ready.set()

    def wait_ready(self):
        if not self._ready.wait(READY_TIMEOUT):
            self.stop()
            pytest.fail('graph fixture did not start:\n' + '\n'.join(self.lines))

    def wait_for_line(self, text, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.lines:
                return True
            time.sleep(0.05)
        return False

    def stop(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=5)


@pytest.fixture(scope='module')
def graph():
    fixture = Graph(installed_action_type())
    fixture.wait_ready()
    yield fixture
    fixture.stop()


# The commands under test, started together: discovery, not CPU, dominates each run.
COMMANDS = {
    'echo_detect': ('topic', 'echo', '/ros2lite_test/chatter', '--once'),
    'echo_best_effort': ('topic', 'echo', '/ros2lite_test/joints', 'sensor_msgs/msg/JointState',
                         '--once'),
    'echo_latched': ('topic', 'echo', '/ros2lite_test/latched', 'std_msgs/msg/String', '--once'),
    'echo_field': ('topic', 'echo', '/ros2lite_test/joints', 'sensor_msgs/msg/JointState',
                   '--once', '--field', 'name'),
    'topic_list': ('topic', 'list', '-t'),
    'topic_info': ('topic', 'info', '/ros2lite_test/chatter'),
    'node_list': ('node', 'list'),
    'service_list': ('service', 'list', '-t'),
    'call_trigger': ('service', 'call', '/ros2lite_test/trigger', 'std_srvs/srv/Trigger'),
    'call_set_bool': ('service', 'call', '/ros2lite_test/set_bool', 'std_srvs/srv/SetBool',
                      '{data: true}'),
    'pub_once': ('topic', 'pub', '--once', '/ros2lite_test/commands', 'std_msgs/msg/String',
                 "{data: 'from the test'}"),
    'interface_show': ('interface', 'show', 'std_msgs/msg/Header'),
    'echo_timeout': ('topic', 'echo', '/ros2lite_test/nobody_publishes', 'std_msgs/msg/String',
                     '--timeout', '1'),
}


def action_commands(action_type):
    if action_type is None:
        return {}
    return {
        'action_list': ('action', 'list', '-t'),
        'send_goal': ('action', 'send_goal', '/ros2lite_test/action', action_type, '{}',
                      '--feedback'),
    }


def run_together(commands, timeout=TIMEOUT):
    """Run ros2 commands concurrently; map name -> CompletedProcess (killed ones: rc -9)."""
    processes = {
        name: subprocess.Popen([str(ROS2), *args], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=ENV)
        for name, args in commands.items()}
    deadline = time.monotonic() + timeout
    results = {}
    for name, process in processes.items():
        try:
            out, err = process.communicate(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            process.kill()
            out, err = process.communicate(timeout=5)
            err += f'\n[killed after {timeout} s]'
        results[name] = subprocess.CompletedProcess(
            process.args, process.returncode, out, err)
    return results


@pytest.fixture(scope='module')
def results(graph):
    return run_together({**COMMANDS, **action_commands(graph.action_type)})


def result_of(results, name):
    result = results[name]
    assert 'Traceback' not in result.stderr, result.stderr
    assert result.returncode == 0, f'rc={result.returncode}\n{result.stderr}'
    return result


def without_discovery_warning(text):
    """Drop ros2cli's 'not published yet' notice (printed when discovery is slow)."""
    return ''.join(line for line in text.splitlines(keepends=True)
                   if not line.startswith('WARNING: topic ['))


def test_topic_echo_once_detects_the_type(results):
    result = result_of(results, 'echo_detect')
    assert re.fullmatch(r"data: 'hello: \d+'\n---\n", without_discovery_warning(result.stdout))


def test_topic_echo_best_effort_publisher_prints_ros2cli_yaml(results):
    result = result_of(results, 'echo_best_effort')
    assert result.stdout == (
        'header:\n'
        '  stamp:\n'
        '    sec: 0\n'
        '    nanosec: 0\n'
        "  frame_id: ''\n"
        'name:\n'
        '- shoulder\n'
        '- elbow\n'
        'position:\n'
        '- 0.1\n'
        '- 1.5e-05\n'
        'velocity: []\n'
        'effort: []\n'
        '---\n')


def test_topic_echo_gets_the_latched_sample_of_a_transient_local_publisher(results):
    result = result_of(results, 'echo_latched')
    assert result.stdout == 'data: latched value\n---\n'


def test_topic_echo_field(results):
    result = result_of(results, 'echo_field')
    assert result.stdout == "['shoulder', 'elbow']\n---\n"


def test_topic_list_with_types(results):
    result = result_of(results, 'topic_list')
    lines = result.stdout.splitlines()
    assert '/ros2lite_test/chatter [std_msgs/msg/String]' in lines
    assert '/ros2lite_test/joints [sensor_msgs/msg/JointState]' in lines
    assert '/ros2lite_test/latched [std_msgs/msg/String]' in lines
    assert lines == sorted(lines)
    assert not [line for line in lines if '/_' in line]   # hidden topics stay hidden


def test_topic_info(results):
    result = result_of(results, 'topic_info')
    assert re.fullmatch(
        r'Type: std_msgs/msg/String\nPublisher count: 1\nSubscription count: \d+\n',
        result.stdout)


def test_node_list_shows_the_fixture_but_not_hidden_cli_nodes(results):
    result = result_of(results, 'node_list')
    assert '/ros2lite_fixture' in result.stdout.splitlines()
    assert '_ros2cli' not in result.stdout


def test_service_list_with_types(results):
    result = result_of(results, 'service_list')
    lines = result.stdout.splitlines()
    assert '/ros2lite_test/trigger [std_srvs/srv/Trigger]' in lines
    assert '/ros2lite_test/set_bool [std_srvs/srv/SetBool]' in lines


def test_service_call_trigger(results):
    result = result_of(results, 'call_trigger')
    assert re.fullmatch(
        r'(waiting for service to become available\.\.\.\n)?'
        r'requester: making request: std_srvs\.srv\.Trigger_Request\(\)\n\n'
        r"response:\nstd_srvs\.srv\.Trigger_Response\(success=True, message='triggered \d+'\)"
        r'\n\n', result.stdout)


def test_service_call_with_yaml_values(results):
    result = result_of(results, 'call_set_bool')
    assert 'requester: making request: std_srvs.srv.SetBool_Request(data=True)\n' in result.stdout
    assert ("response:\nstd_srvs.srv.SetBool_Response(success=True, message='data was True')"
            in result.stdout)


def test_topic_pub_once_reaches_a_subscriber(graph, results):
    result = result_of(results, 'pub_once')
    assert ("publisher: beginning loop\n"
            "publishing #1: std_msgs.msg.String(data='from the test')\n\n") in result.stdout
    assert graph.wait_for_line('received: from the test', timeout=5), graph.lines


def test_topic_hz_reports_the_rate_and_stops_cleanly_on_ctrl_c(graph):
    process = subprocess.Popen(
        [str(ROS2), 'topic', 'hz', '/ros2lite_test/chatter'], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, env=ENV)
    lines = []

    def read():
        for line in process.stdout:
            lines.append(line)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline and not any(
            line.startswith('average rate:') for line in lines):
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    try:
        _, err = process.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        raise
    reader.join(timeout=5)
    text = ''.join(lines)
    match = re.search(r'average rate: (\d+\.\d{3})\n\tmin: \d+\.\d{3}s max: \d+\.\d{3}s '
                      r'std dev: \d+\.\d{5}s window: \d+\n', text)
    assert match, text
    assert 12.0 < float(match.group(1)) < 28.0      # the fixture publishes at 20 Hz
    assert process.returncode == 130
    assert 'Traceback' not in err, err


def test_topic_echo_timeout_ends_a_wait_without_messages(results):
    result = result_of(results, 'echo_timeout')
    assert result.stdout == ''


def test_interface_show_header(results):
    result = result_of(results, 'interface_show')
    assert result.stdout.startswith('# Standard metadata for higher-level stamped data types.\n')
    assert 'builtin_interfaces/Time stamp\n\tint32 sec\n\tuint32 nanosec\n' in result.stdout
    assert result.stdout.endswith('string frame_id\n')


def test_action_list_and_send_goal(graph, results):
    if graph.action_type is None:
        pytest.skip('no action type with type support is installed (the ROS 2 Jazzy wheels '
                    'ship none); source scripts/env.sh with ros2_ws built (ubot5_interfaces '
                    'has one) to run this test')
    listed = result_of(results, 'action_list')
    assert f'/ros2lite_test/action [{graph.action_type}]' in listed.stdout.splitlines()
    result = result_of(results, 'send_goal')
    out = result.stdout
    assert out.startswith('Waiting for an action server to become available...\n'
                          'Sending goal:\n     ')
    assert re.search(r'\nGoal accepted with ID: [0-9a-f]{32}\n\n', out)
    assert '\nFeedback:\n    ' in out
    assert '\nResult:\n    ' in out
    assert out.endswith('Goal finished with status: SUCCEEDED\n')
