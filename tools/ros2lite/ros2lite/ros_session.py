"""One short-lived rclpy context, node and executor for a single command.

The node is hidden (``_ros2cli_<pid>``, like ros2cli's own nodes) and has no parameter
services.  Waiting is done by the executor with timers and futures, never by sleeping
in a loop.  Leaving the ``with`` block always destroys the node and shuts the context
down, also after Ctrl-C.

Signals: rclpy's own SIGINT/SIGTERM handlers shut the context down asynchronously, from
under the running executor (this crashed ``topic hz`` now and then, and leaves no way to
cancel an action goal).  So they are not installed: Ctrl-C is Python's KeyboardInterrupt,
SIGTERM becomes SystemExit(143), both raised in the main thread; the executor waits in
bounded steps (SIGNAL_CHECK_PERIOD) so that they are noticed promptly.
"""

import os
import signal
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

NODE_NAME_PREFIX = '_ros2cli'
GRAPH_POLL_PERIOD = 0.05
SIGNAL_CHECK_PERIOD = 0.2


def default_node_name(suffix=None):
    name = f'{NODE_NAME_PREFIX}_{os.getpid()}'
    return f'{name}_{suffix}' if suffix else name


def _terminate(signum, frame):
    raise SystemExit(128 + signum)


class RosSession:
    """Context manager: ``with RosSession() as ros: ros.node ...; ros.spin_until(future)``."""

    def __init__(self, node_name=None):
        self.node_name = node_name or default_node_name()
        self.node = None
        self.executor = None
        self._context_started = False
        self._previous_handlers = {}
        self._stop = None
        self.deadline = None  # time.monotonic() after which no spinning continues

    def __enter__(self):
        # Also when started with SIGINT ignored (a background job of a script), as rclpy would.
        self._previous_handlers = {
            signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler),
            signal.SIGTERM: signal.signal(signal.SIGTERM, _terminate),
        }
        try:
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            self._context_started = True
            self.node = rclpy.create_node(self.node_name, start_parameter_services=False)
            self.executor = SingleThreadedExecutor()
            self.executor.add_node(self.node)
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, exc_type, exc, traceback):
        self.close()
        return False

    def close(self):
        """Tear everything down; best effort, as this also runs after an interrupt."""
        steps = []
        if self.executor is not None:
            steps.append(lambda: self.executor.shutdown(timeout_sec=0))
        if self.node is not None:
            steps.append(self.node.destroy_node)
        if self._context_started:
            steps.append(rclpy.try_shutdown)
        for step in steps:
            try:
                step()
            except Exception:  # nothing useful to report while exiting
                pass
        self.executor = None
        self.node = None
        self._context_started = False
        for signum, handler in self._previous_handlers.items():
            if handler is not None:
                signal.signal(signum, handler)
        self._previous_handlers = {}

    def ok(self):
        return rclpy.ok()

    def set_timeout(self, seconds):
        """End every wait of this session, including spin_forever(), after ``seconds``."""
        self.deadline = time.monotonic() + seconds

    def spin_until(self, future, timeout_sec=None):
        """Spin until ``future`` is done or the timeout (or session deadline) passes.

        Returns future.done().
        """
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        if self.deadline is not None:
            deadline = self.deadline if deadline is None else min(deadline, self.deadline)
        while not future.done() and rclpy.ok():
            step = SIGNAL_CHECK_PERIOD
            if deadline is not None:
                step = min(step, deadline - time.monotonic())
                if step <= 0:
                    break
            self.executor.spin_until_future_complete(future, timeout_sec=step)
        return future.done()

    def spin_for(self, seconds):
        """Process callbacks for ``seconds`` seconds."""
        if seconds > 0:
            self.spin_until(Future(), timeout_sec=seconds)

    def spin_forever(self):
        """Process callbacks until Ctrl-C or until ``stop()`` is called."""
        self._stop = Future()
        self.spin_until(self._stop)

    def stop(self):
        if self._stop is not None and not self._stop.done():
            self._stop.set_result(True)

    def wait_for(self, predicate, timeout_sec=None, period=GRAPH_POLL_PERIOD):
        """Spin until ``predicate()`` is true (checked by a timer); return its last value."""
        result = predicate()
        if result:
            return result
        future = Future()

        def check():
            value = predicate()
            if value and not future.done():
                future.set_result(value)

        timer = self.node.create_timer(period, check)
        try:
            self.spin_until(future, timeout_sec=timeout_sec)
        finally:
            self.node.destroy_timer(timer)
        return future.result() if future.done() else predicate()
