"""One short-lived rclpy context, node and executor for a single command.

The node is hidden (``_ros2cli_<pid>``, like ros2cli's own nodes) and has no parameter
services.  Waiting is done by the executor with timers and futures, never by sleeping
in a loop.  Leaving the ``with`` block always destroys the node and shuts the context
down, also after Ctrl-C.
"""

import os
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

NODE_NAME_PREFIX = '_ros2cli'
GRAPH_POLL_PERIOD = 0.05


def default_node_name(suffix=None):
    name = f'{NODE_NAME_PREFIX}_{os.getpid()}'
    return f'{name}_{suffix}' if suffix else name


class RosSession:
    """Context manager: ``with RosSession() as ros: ros.node ...; ros.spin_until(future)``.

    ``handle_sigint=False`` leaves SIGINT to Python (KeyboardInterrupt) instead of rclpy's
    handler, which would shut the context down at once; a command that must still talk
    to the graph after Ctrl-C (cancelling an action goal) needs that, and then spins in
    bounded steps so that the interrupt is noticed.
    """

    def __init__(self, node_name=None, *, handle_sigint=True):
        self.node_name = node_name or default_node_name()
        self.handle_sigint = handle_sigint
        self.node = None
        self.executor = None
        self._context_started = False

    def __enter__(self):
        options = SignalHandlerOptions.ALL if self.handle_sigint else SignalHandlerOptions.NO
        rclpy.init(signal_handler_options=options)
        self._context_started = True
        self.node = rclpy.create_node(self.node_name, start_parameter_services=False)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        return self

    def __exit__(self, exc_type, exc, traceback):
        self.close()
        return False

    def close(self):
        if self.executor is not None:
            self.executor.shutdown(timeout_sec=0)
            self.executor = None
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
        if self._context_started:
            rclpy.try_shutdown()
            self._context_started = False

    def ok(self):
        return rclpy.ok()

    def spin_until(self, future, timeout_sec=None):
        """Spin until ``future`` is done or the timeout passes; return future.done()."""
        if self.handle_sigint:
            self.executor.spin_until_future_complete(future, timeout_sec=timeout_sec)
            return future.done()
        # Without rclpy's SIGINT handler a blocking wait would hide Ctrl-C: wait in steps.
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        while not future.done() and rclpy.ok():
            step = 0.2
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
        """Process callbacks until Ctrl-C or until ``stop()`` completes the stop future."""
        self._stop = Future()
        self.spin_until(self._stop)

    def stop(self):
        stop = getattr(self, '_stop', None)
        if stop is not None and not stop.done():
            stop.set_result(True)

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
