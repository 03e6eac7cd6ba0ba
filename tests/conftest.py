"""Integration tests over DDS: each session on its own ROS_DOMAIN_ID, localhost only.

Nodes are started with the project's scripts, as a user would start them.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(100, 199)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import rclpy  # noqa: E402  (after the domain is chosen)
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402


class Probe:
    """A test-side node: collects messages and calls services, spun in a background thread."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node(f"test_probe_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._messages: dict[str, list] = {}
        self._lock = threading.Lock()
        self.callback_errors: list[str] = []
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        """Spin until the context shuts down. A callback that raises (rclpy re-raises it from
        spin_once) is reported and spinning goes on: one bad callback must not silence every
        later test's subscriptions."""
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception as exc:
                if not self.context.ok():
                    return
                self.callback_errors.append(repr(exc))
                print(f"[probe] a callback raised, spinning on: {exc!r}", file=sys.stderr)

    def subscribe(self, msg_type, topic: str, qos=qos_profile_sensor_data, keep: int = 2000):
        """Collect `topic` from now on; subscribing again only clears what was collected."""
        if topic in self._messages:
            self.clear(topic)
            return
        self._messages[topic] = []

        def callback(msg):
            with self._lock:
                buf = self._messages[topic]
                buf.append(msg)
                if len(buf) > keep:
                    del buf[: len(buf) - keep]

        self.node.create_subscription(msg_type, topic, callback, qos)

    def messages(self, topic: str) -> list:
        with self._lock:
            return list(self._messages[topic])

    def clear(self, topic: str) -> None:
        with self._lock:
            self._messages[topic].clear()

    def wait_for(self, topic: str, count: int = 1, timeout_s: float = 20.0) -> list:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msgs = self.messages(topic)
            if len(msgs) >= count:
                return msgs
            time.sleep(0.02)
        errors = f"; the probe's callbacks raised: {self.callback_errors[-3:]}" \
            if self.callback_errors else ""
        raise AssertionError(f"fewer than {count} messages on {topic} within {timeout_s} s"
                             f"{errors}")

    def call(self, srv_type, name: str, request, timeout_s: float = 10.0):
        client = self.node.create_client(srv_type, name)
        try:
            assert client.wait_for_service(timeout_sec=timeout_s), f"service {name} not available"
            future = client.call_async(request)
            deadline = time.monotonic() + timeout_s
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.01)
            assert future.done(), f"service {name} did not answer within {timeout_s} s"
            return future.result()
        finally:
            self.node.destroy_client(client)

    def destroy_in_spin_thread(self, entity, timeout_s: float = 5.0) -> None:
        """Destroy `entity` (an ActionServer made on this probe's node) on the spin thread:
        destroyed from the test thread it can vanish while the executor puts it into its wait
        set ("action server pointer is invalid", raised in the spin thread)."""
        task = self.executor.create_task(entity.destroy)
        deadline = time.monotonic() + timeout_s
        while not task.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert task.done(), f"{entity!r} not destroyed within {timeout_s} s"
        task.result()

    def publisher(self, msg_type, topic: str, qos=10):
        return self.node.create_publisher(msg_type, topic, qos)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=2.0)


class ActionSide:
    """The action client on its own node, spun only by the test thread: rclpy's ActionClient
    drops responses that arrive (in another executor thread) before it has filed the request's
    sequence number ("Ignoring unexpected ... response")."""

    def __init__(self, probe, action_type, name):
        from rclpy.action import ActionClient
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        self.node = Node(f"test_action_side_{id(self)}", context=probe.context)
        self.executor = SingleThreadedExecutor(context=probe.context)
        self.executor.add_node(self.node)
        self.client = ActionClient(self.node, action_type, name)

    def wait(self, future, timeout_s, what):
        self.executor.spin_until_future_complete(future, timeout_sec=timeout_s)
        assert future.done(), f"{what} did not complete within {timeout_s} s"
        return future.result()

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self):
        self.client.destroy()
        self.executor.shutdown()
        self.node.destroy_node()


class NodeProcess:
    """A node started by one of the project's scripts; its output kept for failure messages."""

    def __init__(self, *command: str, log_name: str):
        log_dir = Path(os.environ.get("UBOT5_TEST_LOGS", "/tmp"))
        self.log_path = log_dir / f"ubot5_{log_name}_{os.getpid()}.log"
        self._log = open(self.log_path, "w")
        self.process = subprocess.Popen([str(c) for c in command], cwd=ROOT, stdout=self._log,
                                        stderr=subprocess.STDOUT, start_new_session=True)

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def alive(self) -> bool:
        return self.process.poll() is None

    def stop(self):
        if self.alive():
            os.killpg(self.process.pid, signal.SIGINT)
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        self._log.close()


@pytest.fixture(scope="session")
def probe():
    p = Probe()
    yield p
    p.close()


@pytest.fixture(scope="module")
def sim(probe):
    """The simulator, started by scripts/sim.sh, publishing joint states."""
    from sensor_msgs.msg import JointState

    # seed 0: the robot whose calibration ubot5_driver/config/joint_torque_gains.yaml holds
    proc = NodeProcess(ROOT / "scripts" / "sim.sh", "-p", "seed:=0", log_name="sim")
    probe.subscribe(JointState, "/joint_states")
    probe.subscribe(JointState, "/motor_currents")
    try:
        probe.wait_for("/joint_states", count=10, timeout_s=30.0)
    except AssertionError:
        proc.stop()
        raise AssertionError("simulator did not publish /joint_states:\n" + proc.output()) from None
    yield proc
    proc.stop()
