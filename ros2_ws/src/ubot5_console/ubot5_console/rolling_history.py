"""The last few tens of seconds of plotted values, sampled at the console's update rate."""

from __future__ import annotations

import threading
from collections import deque


class RollingHistory:
    """Rows `(t_s, values)` kept for `window_s` [s] (wall time, seconds since the epoch);
    `values` is any JSON-ready object (None where a value was stale or bad). Thread-safe: the
    node appends, the web server reads."""

    def __init__(self, window_s: float):
        if not window_s > 0:
            raise ValueError(f"window_s must be > 0, not {window_s}")
        self.window_s = window_s
        self._rows: deque[tuple[float, object]] = deque()
        self._lock = threading.Lock()

    def append(self, t_s: float, values) -> None:
        with self._lock:
            if self._rows and t_s < self._rows[-1][0]:
                self._rows.clear()  # the wall clock stepped back
            self._rows.append((t_s, values))
            while self._rows and self._rows[0][0] < t_s - self.window_s:
                self._rows.popleft()

    def since(self, t_s: float | None) -> list[tuple[float, object]]:
        """Rows newer than `t_s` (all rows for None), oldest first."""
        with self._lock:
            if t_s is None:
                return list(self._rows)
            out = []
            for row in reversed(self._rows):
                if row[0] <= t_s:
                    break
                out.append(row)
            out.reverse()
            return out

    def __len__(self) -> int:
        with self._lock:
            return len(self._rows)
