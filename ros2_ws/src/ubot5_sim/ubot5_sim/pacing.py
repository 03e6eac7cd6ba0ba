"""Keeps simulated time in step with wall time at a chosen real-time factor."""

from __future__ import annotations

import time


class RealTimePacer:
    """Sleeps so that simulated time advances `real_time_factor` times as fast as wall time.

    A factor of 0 runs as fast as possible. When the simulation falls behind by more than
    `max_lag_s` of wall time it stops trying to catch up (no burst of steps after a stall).
    """

    def __init__(self, real_time_factor: float, max_lag_s: float = 0.1, clock=time.monotonic,
                 sleep=time.sleep):
        if real_time_factor < 0:
            raise ValueError("real_time_factor must be >= 0")
        self.real_time_factor = real_time_factor
        self.max_lag_s = max_lag_s
        self._clock = clock
        self._sleep = sleep
        self._wall_start = clock()
        self._sim_start = 0.0

    def restart(self, sim_time_s: float) -> None:
        self._wall_start = self._clock()
        self._sim_start = sim_time_s

    def wait(self, sim_time_s: float) -> None:
        """Call after advancing to `sim_time_s` [s]; returns when wall time has caught up."""
        if self.real_time_factor == 0:
            return
        target = self._wall_start + (sim_time_s - self._sim_start) / self.real_time_factor
        now = self._clock()
        if target > now:
            self._sleep(target - now)
        elif now - target > self.max_lag_s:
            self.restart(sim_time_s)


class RealTimeFactorReport:
    """Measures the achieved real-time factor; a report line every `period_s` of wall time."""

    def __init__(self, period_s: float, clock=time.monotonic):
        self.period_s = period_s
        self._clock = clock
        self._wall0 = clock()
        self._sim0: float | None = None

    def update(self, sim_time_s: float) -> str | None:
        if self.period_s <= 0:
            return None
        if self._sim0 is None:
            self._sim0 = sim_time_s
            self._wall0 = self._clock()
            return None
        wall = self._clock() - self._wall0
        if wall < self.period_s:
            return None
        simulated = sim_time_s - self._sim0
        self._sim0, self._wall0 = sim_time_s, self._clock()
        return (f"real-time factor {simulated / wall:.2f} "
                f"(simulated {simulated:.2f} s in {wall:.2f} s wall)")
