"""A hidden companion node, spun by an executor of its own in a thread of its own.

rclpy adds whole nodes to an executor, not callback groups. Two uses here:
- High-rate subscriptions of a node whose service or action callbacks block (a tare waiting
  for currents to settle, a stiction routine, a force profile, a grasp) and so need a
  multi-threaded executor, while they wait for the very stream the node receives. rclpy's
  `MultiThreadedExecutor` (Jazzy) cannot keep up with 500 Hz streams on a 2-core machine: it
  rescans every queued callback after each wait; it fell seconds behind and paired joint
  states with motor currents up to 7 s apart. On the companion the stream has a
  single-threaded executor to itself; the owner keeps its services, actions and timers.
- Service clients of a node on a single-threaded executor that must wait for a response in
  a callback: the companion's thread completes the future.

The companion is `_<owner>_companion`, in the owner's namespace. Names are resolved by the
owner (its namespace and remappings apply); the companion takes no command-line arguments of
its own. Its callbacks run in its thread: they share state with the owner's callbacks only
under the owner's locks.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from ubot5_node_support.log_throttle import KeyedThrottle
from ubot5_node_support.node_main import RCLError

SPIN_TIMEOUT_S = 0.1
JOIN_TIMEOUT_S = 2.0


class CompanionNode:
    """A companion node of `owner`, spun in a thread of its own.

    Create its subscriptions and clients first, then `start()`; `stop()` (idempotent) before
    the owner is destroyed. The executor is single-threaded: rclpy's events executor, spun in
    a thread beside a multi-threaded one, left the compliance controller's current commands
    gaps of over 100 ms of simulated time (its DDS test's arm deflected 126 mm for 32 mm; 30 mm
    on the single-threaded one).
    """

    def __init__(self, owner: Node):
        self._owner = owner
        self.node = Node(f"_{owner.get_name()}_companion", namespace=owner.get_namespace(),
                         context=owner.context, use_global_arguments=False,
                         enable_rosout=False, start_parameter_services=False)
        self._executor = SingleThreadedExecutor(context=owner.context)
        self._executor.add_node(self.node)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True,
                                        name=f"{owner.get_name()} companion")
        self._throttle = KeyedThrottle(2.0)
        self.callback_failures = 0

    def subscribe(self, msg_type, topic: str, callback: Callable, qos: QoSProfile | int):
        """Subscribe to `topic` as the owner names it (relative names in the owner's
        namespace, the owner's remappings applied)."""
        return self.node.create_subscription(msg_type, self._owner.resolve_topic_name(topic),
                                             callback, qos)

    def client(self, srv_type, service: str):
        """A client of `service` as the owner names it; its futures complete in the
        companion's thread, so an owner's callback may wait for them."""
        return self.node.create_client(srv_type, self._owner.resolve_service_name(service))

    def start(self) -> None:
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def _spin(self) -> None:
        context = self._owner.context
        while context.ok() and not self._stopping.is_set():
            try:
                self._executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
            except ExternalShutdownException:
                return
            except RCLError:
                if context.ok() and not self._stopping.is_set():
                    raise
                return
            except Exception:  # a bug in a callback: the stream goes on, and the log says so
                self.callback_failures += 1
                text = self._throttle.admit("failure", "companion callback failed:\n"
                                            + traceback.format_exc())
                if text is not None:
                    self._owner.get_logger().error(text)

    def stop(self) -> None:
        """Stop the thread and destroy the companion node."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        if self._thread.is_alive():
            self._thread.join(timeout=JOIN_TIMEOUT_S)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
