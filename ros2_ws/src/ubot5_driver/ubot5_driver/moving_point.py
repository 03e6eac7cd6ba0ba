"""A point that moves toward its target (or along a path of targets) at a set speed, ROS-free.

Used for the virtual-spring equilibrium (thesis 5.2.2, 6: "moving an equilibrium point at
constant speed") and for the endpoint controller's reference. Positions [m], speeds [m/s].
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np


class MovingPointError(ValueError):
    """A non-finite point, a wrong shape or a non-positive speed."""


def _point(value, what: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (3,):
        raise MovingPointError(f"{what}: expected 3 values, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise MovingPointError(f"{what}: NaN/Inf rejected")
    return array.copy()


def _speed(value) -> float:
    speed = float(value)
    if not (math.isfinite(speed) and speed > 0):
        raise MovingPointError(f"speed must be finite and > 0 m/s, got {value!r}")
    return speed


class MovingPoint:
    """A point [m] moving in straight segments through its waypoints at `speed_m_s`."""

    def __init__(self, position_m, speed_m_s: float):
        self._position = _point(position_m, "position [m]")
        self.speed_m_s = _speed(speed_m_s)
        self._waypoints: deque[np.ndarray] = deque()

    @property
    def position_m(self) -> np.ndarray:
        return self._position.copy()

    @property
    def target_m(self) -> np.ndarray:
        """The final waypoint (the position itself when there is none) [m]."""
        return (self._waypoints[-1] if self._waypoints else self._position).copy()

    @property
    def reached(self) -> bool:
        return not self._waypoints

    def reset(self, position_m, keep_path: bool = False) -> None:
        """Jump to `position_m` [m]; stop there unless `keep_path` (then head on from it)."""
        self._position = _point(position_m, "position [m]")
        if not keep_path:
            self._waypoints.clear()

    def set_target(self, target_m, speed_m_s: float | None = None) -> None:
        """Head straight for `target_m` [m] (replacing any path)."""
        self.set_path([target_m], speed_m_s)

    def set_path(self, waypoints_m, speed_m_s: float | None = None) -> None:
        """Follow `waypoints_m` (N x 3) [m] in order (replacing any path)."""
        points = [_point(p, f"waypoint {i} [m]") for i, p in enumerate(waypoints_m)]
        if not points:
            raise MovingPointError("a path needs at least one waypoint")
        if speed_m_s is not None:
            self.speed_m_s = _speed(speed_m_s)
        self._waypoints = deque(points)

    def advance(self, dt_s: float) -> np.ndarray:
        """Move `speed_m_s * dt_s` along the path; returns the new position [m]."""
        if not (math.isfinite(dt_s) and dt_s >= 0):
            raise MovingPointError(f"dt_s must be finite and >= 0, got {dt_s!r}")
        budget = self.speed_m_s * dt_s
        while self._waypoints and budget > 0:
            delta = self._waypoints[0] - self._position
            distance = math.sqrt(float(delta @ delta))
            if distance <= budget:
                self._position = self._waypoints.popleft()
                budget -= distance
            else:
                self._position = self._position + delta * (budget / distance)
                budget = 0.0
        while self._waypoints and np.array_equal(self._waypoints[0], self._position):
            self._waypoints.popleft()
        return self._position.copy()
