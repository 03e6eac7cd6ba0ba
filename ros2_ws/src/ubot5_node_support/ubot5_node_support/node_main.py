"""The `main()` every node of the stack shares: init, build, spin, shut down cleanly.

A node that cannot start (an invalid parameter, a missing file) exits with status 2 and one
line saying why; Ctrl-C and an external shutdown end it quietly, including when the context
goes down while an executor is building its wait set (rclpy then raises RCLError).
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from ubot5_node_support.executors import spin
from ubot5_node_support.parameters import ParameterRangeError

try:
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # a future rclpy that moves it
    RCLError = RuntimeError

STARTUP_FAILURE_EXIT_CODE = 2
# a parameter of the wrong type, or outside its declared range, always means "cannot start"
PARAMETER_ERRORS = (ParameterException, ParameterRangeError)


def run_node(name: str, make_node: Callable[[], Node], *,
             make_executor: Callable[[Node], Executor] | None = None,
             startup_errors: tuple[type[BaseException], ...] = (),
             before_spin: Callable[[], None] | None = None,
             on_shutdown: Callable[[Node], None] | None = None,
             args: list[str] | None = None) -> None:
    """Run one node until Ctrl-C or shutdown.

    name: the executable's name, for the start-up failure message.
    make_node: builds the node (after rclpy.init).
    make_executor: the executor for the built node (default single-threaded).
    startup_errors: exceptions besides PARAMETER_ERRORS that mean "cannot start" when raised
        before the node spins (exit status 2, one line, no traceback).
    before_spin: called once the node is in its executor (e.g. freezing start-up objects).
    on_shutdown: called with the node before it is destroyed (e.g. stop its threads).
    """
    rclpy.init(args=args)
    node = None
    executor = None
    failure = None
    spinning = False
    try:
        node = make_node()
        executor = make_executor(node) if make_executor else SingleThreadedExecutor()
        executor.add_node(node)
        if before_spin is not None:
            before_spin()
        spinning = True
        spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # a real failure, not Ctrl-C shutting the context down under the executor
    except PARAMETER_ERRORS + tuple(startup_errors) as exc:
        if spinning:
            raise  # a failure of the running node is a bug: keep its traceback
        failure = exc
    finally:
        if node is not None:
            if on_shutdown is not None:
                on_shutdown(node)
            node.destroy_node()
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
    if failure is not None:
        print(f"{name}: cannot start: {failure}", file=sys.stderr)
        sys.exit(STARTUP_FAILURE_EXIT_CODE)
