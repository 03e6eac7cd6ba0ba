"""A lateral sweep of the bumper arms across the body's front while exploring, ROS-free.

In the bumper posture the two end-effector spheres (8 cm) sit 0.19 m either side of the
centre line: the whole 0.28 m chassis front lies between them, so a wall end met between
them is felt by the body, not by an end-effector. A static posture cannot cover the front
(two spheres cover 2 x (0.08 m + the wall's thickness) of the ~0.43 m that a wall end can
meet), so while the way ahead is new the compliant equilibria move sideways: each sphere's
centre follows `inner_y_m` .. `outer_y_m` from the centre line as a cosine of period
`period_s` (or at constant speed: `reversal_s`, below; x and z as in the posture), the two
arms in antiphase (one inside while the other is outside: they never meet and the centre is
covered twice per period). A wall between the spheres is met from the side by a sweeping
sphere before the body reaches it (the sphere front leads the chassis front by ~0.11 m:
2.5 s at 0.045 m/s; with a 4 s period every lateral position of the chassis front is met
within 2.5 s).
Elsewhere (cruising where the way was driven, turning, backing up) the equilibria stay
where the sweep left them: going back to the posture could push a sphere into the wall it
just met (the default outer_y_m and ahead_x_m keep the turning sweep within the
posture's 0.28 m).

A smooth cosine keeps the arm's acceleration (and so its inertial spring force) small: the
contact detection sees the spring force, which at a steady equilibrium speed balances its
own damping. For the same reason no target moves faster than the sweep's peak speed: the
sweep's phase runs only while sweeping (it resumes where it was held), and the first move
from the posture onto the sweep glides there at that speed. A jump would move the
equilibrium at the compliance controller's full equilibrium speed (0.15 m/s), and the arm's
lag behind it (~0.2 s over DDS: 2 cm) reads as a contact.

But a cosine dwells at the ends of its travel and crosses the middle at pi / 2 times its
mean speed: for the same peak speed (the impact force grows with it) it comes back to a
point near the outer end later than a sweep at constant speed. With `reversal_s` > 0 the
sphere crosses at constant speed and reverses at each end at constant acceleration in
`reversal_s`: with a 12 s cosine's peak speed and 1 s reversals the period is 8.6 s, and the
sphere centre is more than 1 cm inside the outer end for 7.6 s of it instead of 10 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ARMS = ("left", "right")


class ArmSweepError(ValueError):
    """Bad sweep settings or input."""


@dataclass(frozen=True)
class ArmSweepConfig:
    """Distances [m] (sphere centre from the centre line), period [s]. period 0: off (the
    default: see the README, in compliant mode the arm's null space drifts while sweeping
    and the forearm met side walls)."""

    period_s: float = 0.0
    inner_y_m: float = 0.04  # the sphere (r 0.04) then reaches the centre line
    outer_y_m: float = 0.19
    # sphere centre ahead of base_link while sweeping [m] (0: the posture's): farther ahead
    # the spheres lead the wheels and the chassis by more, so a slower sweep covers them
    ahead_x_m: float = 0.0
    # 0: a cosine; > 0: constant speed across, reversing at each end in this long [s]
    reversal_s: float = 0.0

    def __post_init__(self):
        for name in ("period_s", "inner_y_m", "outer_y_m", "ahead_x_m", "reversal_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ArmSweepError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.period_s > 0 and not self.inner_y_m < self.outer_y_m:
            raise ArmSweepError("inner_y_m must be below outer_y_m")
        if self.period_s > 0 and self.reversal_s > 0.5 * self.period_s:
            raise ArmSweepError("reversal_s must be at most half of period_s (the two "
                                "reversals of a period)")

    @property
    def enabled(self) -> bool:
        return self.period_s > 0

    def peak_speed_m_s(self) -> float:
        """The sweep's largest equilibrium speed [m/s] (mid-sweep)."""
        if not self.enabled:
            return 0.0
        travel_m = self.outer_y_m - self.inner_y_m
        if self.reversal_s > 0:
            return 2.0 * travel_m / (self.period_s - self.reversal_s)
        return math.pi * travel_m / self.period_s

    def inward_m(self, period_fraction: float) -> float:
        """How far [m] inside the outer end the sphere centre is, a `period_fraction` of a
        period after it was at the outer end (0 there, `outer_y_m - inner_y_m` at 0.5)."""
        travel_m = self.outer_y_m - self.inner_y_m
        u = period_fraction % 1.0
        if self.reversal_s <= 0:
            return 0.5 * travel_m * (1.0 - math.cos(2.0 * math.pi * u))
        t_s = min(u, 1.0 - u) * self.period_s  # time from the outer end, 0 .. period / 2
        half_s = 0.5 * self.period_s
        speed = self.peak_speed_m_s()
        accel = 2.0 * speed / self.reversal_s
        ramp_s = 0.5 * self.reversal_s
        if t_s <= ramp_s:
            return 0.5 * accel * t_s ** 2
        if t_s >= half_s - ramp_s:
            return travel_m - 0.5 * accel * (half_s - t_s) ** 2
        return 0.25 * speed * self.reversal_s + speed * (t_s - ramp_s)


class ArmSweep:
    """Equilibrium targets of both arms (base frame [m]) for a time and an activity."""

    def __init__(self, posture_base_m: dict, config: ArmSweepConfig | None = None):
        """`posture_base_m`: arm ("left"/"right") -> end-effector position in the bumper
        posture (base frame, x ahead, y left) [m]."""
        self.config = config or ArmSweepConfig()
        self.posture_base_m = {}
        for arm in ARMS:
            if arm not in posture_base_m:
                raise ArmSweepError(f"no posture position for the {arm} arm")
            point = np.asarray(posture_base_m[arm], dtype=float)
            if point.shape != (3,) or not np.isfinite(point).all():
                raise ArmSweepError(f"{arm} posture position: expected 3 finite values")
            if (point[1] > 0) != (arm == "left"):
                raise ArmSweepError(f"{arm} posture position is on the wrong side (y = "
                                    f"{point[1]:.3f} m)")
            self.posture_base_m[arm] = point
        self._held = {arm: point.copy() for arm, point in self.posture_base_m.items()}
        self._sent: dict = {}
        self._sweep_time_s = 0.0  # the sweep's own clock: runs only while sweeping [s]
        self._last_now_s: float | None = None
        self._was_sweeping = False

    def offset_y_m(self, arm: str, sweep_time_s: float) -> float:
        """|y| [m] of the arm's sphere centre on the sweep path, `sweep_time_s` [s] of
        sweeping in."""
        c = self.config
        fraction = sweep_time_s / c.period_s + (0.0 if arm == "left" else 0.5)
        return c.outer_y_m - c.inward_m(fraction)

    def path_point(self, arm: str, sweep_time_s: float) -> np.ndarray:
        """The arm's target on the sweep path [m] (base frame), `sweep_time_s` [s] in."""
        point = self.posture_base_m[arm]
        target = point.copy()
        target[1] = math.copysign(self.offset_y_m(arm, sweep_time_s), point[1])
        if self.config.ahead_x_m > 0:
            target[0] = self.config.ahead_x_m
        return target

    def targets(self, now_s: float, sweeping: bool) -> dict:
        """arm -> equilibrium target [m] (base frame): moving along the sweep path when
        `sweeping` and enabled (at most at the sweep's peak speed toward it), else held where
        the sweep left it (at first: the posture's position). Calls in time order."""
        if not math.isfinite(now_s):
            raise ArmSweepError("now_s must be finite")
        dt = 0.0 if self._last_now_s is None else max(0.0, now_s - self._last_now_s)
        self._last_now_s = now_s
        active = sweeping and self.config.enabled
        if active:
            if self._was_sweeping:
                self._sweep_time_s += dt
            step_m = self.config.peak_speed_m_s() * dt
            for arm in self.posture_base_m:
                held = self._held[arm]
                gap = self.path_point(arm, self._sweep_time_s) - held
                distance = float(np.linalg.norm(gap))
                self._held[arm] = held + (gap if distance <= step_m else gap * step_m / distance)
        self._was_sweeping = active
        return {arm: target.copy() for arm, target in self._held.items()}

    def new_targets(self, now_s: float, sweeping: bool, tolerance_m: float = 1e-4) -> dict:
        """Like `targets`, but only the arms whose target moved more than `tolerance_m`
        since the last one this returned (all of them at first): what to send."""
        changed = {}
        for arm, target in self.targets(now_s, sweeping).items():
            last = self._sent.get(arm)
            if last is None or np.max(np.abs(target - last)) > tolerance_m:
                changed[arm] = target
                self._sent[arm] = target.copy()
        return changed
