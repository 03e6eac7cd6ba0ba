"""The contact normal of an end-effector sliding along a surface (ROS-free).

A sphere dragged along a wall feels the wall's normal force N n and friction opposing the
slide, up to mu N along -t (t: the sliding direction, tangent to the wall); the force sensed
is f = N n - mu N t, tilted from the normal by atan(mu) (27 deg for mu = 0.5). An arm sweeping
sideways while the body creeps toward a wall meets it that way: the force builds for seconds
while the sphere slides, and f / |f| puts the wall that many degrees off (the maze's careful
profile: 27-55 deg on every bump of maze 4). A compliant arm's lag behind its moving
equilibrium adds to the same tangential part: maze 16 had bumps at 45 and 48 deg, hence the
60 deg default limit below (a sphere driven into the surface within 30 deg of its normal is
not taken for a slide).

Sliding, the sphere cannot enter the surface, so its displacement over the last
`window_s` is tangent to it: the normal is the part of f perpendicular to that displacement.
`SlidingNormal` keeps the centres and corrects the normal when the data say it slid: it moved
at least `min_slide_m` over the window, against the sensed force's tangential part (friction
opposes sliding) and by an angle from f / |f| of at most `max_friction_angle_rad` (mu <=
tan of it). Otherwise (at rest, or driving into the surface: the displacement then points
along -f) the normal stays f / |f|.

Frames: the centre and the force in one frame (base_link). A base moving at v relative to
the surface adds -v to the centre's displacement in its own frame; at the careful profile's
creep (0.0065 m/s against the sweep's 0.039 m/s) that tilts the correction by at most
atan(0.0065 / 0.039) = 9.5 deg.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np


class SlidingContactError(ValueError):
    """Bad settings or input for the sliding-contact normal."""


@dataclass(frozen=True)
class SlidingContactConfig:
    """Window over which the end-effector's slide is measured [s] (0: off), the least slide
    that counts [m], and the largest friction angle corrected [rad]."""

    window_s: float = 0.0
    min_slide_m: float = 0.005
    max_friction_angle_rad: float = math.radians(60.0)

    def __post_init__(self):
        values = (self.window_s, self.min_slide_m, self.max_friction_angle_rad)
        if not all(math.isfinite(v) for v in values):
            raise SlidingContactError("sliding-contact settings must be finite")
        if self.window_s < 0 or self.min_slide_m <= 0:
            raise SlidingContactError("need window_s >= 0 and min_slide_m > 0")
        if not 0 < self.max_friction_angle_rad < math.pi / 2:
            raise SlidingContactError("max_friction_angle_rad must be in (0, pi/2)")

    @property
    def enabled(self) -> bool:
        return self.window_s > 0


class SlidingNormal:
    """One end-effector's centre history and the normal it implies for a sensed force."""

    def __init__(self, config: SlidingContactConfig):
        self.config = config
        self._centres: deque = deque()  # (stamp [s], centre (3,) [m])

    def clear(self) -> None:
        self._centres.clear()

    def add(self, stamp_s: float, centre_m) -> None:
        """Record the end-effector centre [m] (3,) at `stamp_s` [s] (nondecreasing)."""
        if not self.config.enabled:
            return
        c = np.asarray(centre_m, dtype=float)
        if c.shape != (3,) or not (np.isfinite(c).all() and math.isfinite(stamp_s)):
            raise SlidingContactError("need a finite 3-vector centre and stamp")
        if self._centres and stamp_s < self._centres[-1][0]:
            self.clear()  # the clock went back: the history means nothing
        self._centres.append((float(stamp_s), c.copy()))
        while len(self._centres) > 2 and self._centres[1][0] <= stamp_s - self.config.window_s:
            self._centres.popleft()

    def slide_m(self) -> np.ndarray | None:
        """The centre's displacement over the window [m] (3,), or None before a full window."""
        if len(self._centres) < 2:
            return None
        (t0, c0), (t1, c1) = self._centres[0], self._centres[-1]
        if t1 - t0 < 0.9 * self.config.window_s:
            return None
        return c1 - c0

    def normal(self, force_n) -> tuple[np.ndarray, float]:
        """Unit contact normal (3,) for the sensed force (3,; from the object into the
        end-effector) and the angle [rad] it was turned from f / |f| (0: not sliding)."""
        f = np.asarray(force_n, dtype=float)
        mag = float(np.linalg.norm(f))
        if f.shape != (3,) or not np.isfinite(f).all() or mag == 0.0:
            raise SlidingContactError("need a finite, nonzero 3-vector force")
        plain = f / mag
        d = self.slide_m()  # None while off: nothing is recorded
        if d is None:
            return plain, 0.0
        length = float(np.linalg.norm(d))
        if length < self.config.min_slide_m:
            return plain, 0.0
        t = d / length
        along = float(plain @ t)
        if along >= 0.0:  # friction cannot push the way it slides
            return plain, 0.0
        angle = math.asin(min(1.0, -along))
        if angle > self.config.max_friction_angle_rad:
            return plain, 0.0  # mostly moving into the surface, not along it
        n = plain - along * t
        return n / float(np.linalg.norm(n)), angle
