"""Throttling of repeated warnings per distinct message (rclpy throttles per call site)."""

from __future__ import annotations

import threading
import time


class KeyedThrottle:
    """Lets a message through at most once per `interval_s` [s] per key, counting what it held
    back. Thread-safe (nodes warn from executor and worker threads)."""

    def __init__(self, interval_s: float = 2.0, clock=time.monotonic, max_keys: int = 1000):
        self.interval_s = interval_s
        self._clock = clock
        self._max_keys = max_keys
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self._lock = threading.Lock()

    def admit(self, key: str, text: str | None = None) -> str | None:
        """The text to log now (`text`, default the key, with a count of suppressed repeats),
        or None to stay quiet."""
        text = key if text is None else text
        now = self._clock()
        with self._lock:
            last = self._last.get(key)
            if last is not None and now - last < self.interval_s:
                self._suppressed[key] = self._suppressed.get(key, 0) + 1
                return None
            if len(self._last) >= self._max_keys:
                self._last.clear()
                self._suppressed.clear()
            self._last[key] = now
            repeats = self._suppressed.pop(key, 0)
        return f"{text} (repeated {repeats} more times)" if repeats else text
