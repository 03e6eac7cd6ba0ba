"""A force-profile primitive: ramp up, hold, ramp down (ApplyForceProfile), ROS-free.

The force along the unit `direction` rises linearly from 0 to `magnitude_n` over `ramp_s`,
stays there for `hold_s` and falls back to 0 over `ramp_s`. Times [s], forces [N].
"""

from __future__ import annotations

import math

import numpy as np

PHASES = ("ramp_up", "hold", "ramp_down", "done")


class ForceProfileError(ValueError):
    """A zero or non-finite direction, a negative magnitude or negative durations."""


class ForceProfile:
    """One push, started at `start_s` [s]."""

    def __init__(self, direction, magnitude_n: float, ramp_s: float, hold_s: float,
                 start_s: float):
        d = np.asarray(direction, dtype=float)
        if d.shape != (3,) or not np.isfinite(d).all():
            raise ForceProfileError("direction must be 3 finite values")
        norm = float(np.linalg.norm(d))
        if norm < 1e-9:
            raise ForceProfileError("direction must not be zero")
        values = (magnitude_n, ramp_s, hold_s, start_s)
        if not all(math.isfinite(float(v)) for v in values):
            raise ForceProfileError("magnitude, ramp, hold and start must be finite")
        if magnitude_n < 0 or ramp_s < 0 or hold_s < 0:
            raise ForceProfileError("magnitude_n, ramp_s and hold_s must be >= 0")
        self.direction = d / norm
        self.magnitude_n = float(magnitude_n)
        self.ramp_s = float(ramp_s)
        self.hold_s = float(hold_s)
        self.start_s = float(start_s)
        self.hold_start_s = self.start_s + self.ramp_s
        self.hold_end_s = self.hold_start_s + self.hold_s
        self.end_s = self.hold_end_s + self.ramp_s

    def phase(self, now_s: float) -> str:
        if now_s < self.hold_start_s:
            return "ramp_up"
        if now_s < self.hold_end_s:
            return "hold"
        if now_s < self.end_s:
            return "ramp_down"
        return "done"

    def magnitude_at(self, now_s: float) -> float:
        """Force magnitude at `now_s` [N] (0 before the start and after the end)."""
        if now_s <= self.start_s or now_s >= self.end_s:
            return 0.0
        if now_s < self.hold_start_s:
            return self.magnitude_n * (now_s - self.start_s) / self.ramp_s
        if now_s < self.hold_end_s:
            return self.magnitude_n
        return self.magnitude_n * (self.end_s - now_s) / self.ramp_s if self.ramp_s else 0.0

    def force_n(self, now_s: float) -> np.ndarray:
        """Force vector at `now_s` [N]."""
        return self.magnitude_at(now_s) * self.direction

    def done(self, now_s: float) -> bool:
        return now_s >= self.end_s
