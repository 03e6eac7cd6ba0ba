"""The executor for nodes on a high-rate sensor stream.

rclpy's `SingleThreadedExecutor` rebuilds its wait set in Python for every callback, which
costs a few hundred microseconds at 500-1000 messages per second and, on a loaded machine,
ms-long tails. rclpy's `EventsExecutor` (rclpy.experimental, in Jazzy) dispatches from a C++
event queue. It serves one thread, so it suits nodes whose callbacks never block.
"""

from __future__ import annotations

import gc

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor

try:
    from rclpy.experimental import EventsExecutor
except ImportError:  # an rclpy without the events executor
    EventsExecutor = None


def sensor_stream_executor(kind: str = "events", context=None) -> Executor:
    """`kind` "events" (EventsExecutor where rclpy has it, else single-threaded) or "single"
    (SingleThreadedExecutor)."""
    if kind not in ("events", "single"):
        raise ValueError(f"executor '{kind}' unknown (events, single)")
    if kind == "events" and EventsExecutor is not None:
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin(executor: Executor, context=None) -> None:
    """Spin until the context shuts down. (The EventsExecutor's own `spin()` in the Jazzy
    wheels dispatched no callbacks when tried here; `spin_once` in a loop does.)"""
    context = context or rclpy.get_default_context()
    try:
        while context.ok():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass


def freeze_startup_objects() -> None:
    """Move everything allocated so far (models, modules, node) out of the garbage
    collector's generations, so later collections scan only the objects made per message
    and stay short."""
    gc.collect()
    gc.freeze()
