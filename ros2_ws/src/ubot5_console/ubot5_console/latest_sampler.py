"""The newest message of a topic, taken when the console wants it.

rclpy runs a Python callback per message: for the 500 Hz streams the console shows
(currents, odometry, two wrenches) that measured 53 % of a core on this project's 2-core
machine. The console needs only the newest sample per update, so these subscriptions keep a
history of one in the middleware and are never spun by an executor: `take()` reads the newest
sample (if any arrived since the last take) the way rclpy's executor does
(`Subscription.handle.take_message`), at about 7 % of a core for the same streams.
"""

from __future__ import annotations

from rclpy.qos import HistoryPolicy, QoSProfile


class LatestSampler:
    """Subscribes `node` (one that no executor spins) to `topic` with `qos` cut to a history of
    one sample; `raw`: take the serialized bytes instead of a message."""

    def __init__(self, node, msg_type, topic: str, qos: QoSProfile, raw: bool = False):
        one = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=qos.reliability,
                         durability=qos.durability)
        self.topic = topic
        self.raw = raw
        self._subscription = node.create_subscription(msg_type, topic, self._unused, one,
                                                      raw=raw)

    @staticmethod
    def _unused(_msg) -> None:  # pragma: no cover - never spun
        raise RuntimeError("LatestSampler subscriptions must not be spun by an executor")

    @property
    def resolved_topic(self) -> str:
        return self._subscription.topic_name

    def take(self):
        """The newest message (or its bytes) since the last take, or None."""
        sub = self._subscription
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, self.raw)
        return None if taken is None else taken[0]
