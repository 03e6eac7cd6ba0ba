"""A held object's mass brought into the balance model over time, ROS-free.

A mass that enters the pendulum at once asks for the whole lean back in one step; ramped in
(the grasp experiment: over the lift's first second, README "Balancing") the lean follows
the weight the hands take up. `PayloadRamp` holds what the operator asked for (mass [kg],
point in base_link [m], ramp [s]) and gives the mass for any control time; the balance node
feeds it to `BalanceController.set_payload`, whose tolerances decide when the gains are
re-derived.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class PayloadRampError(ValueError):
    """A payload request out of bounds."""


@dataclass(frozen=True)
class PayloadLimits:
    """Bounds of a payload request: mass [kg], distance of its point from the axle [m],
    ramp duration [s]."""

    max_mass_kg: float = 5.0
    max_distance_m: float = 1.0
    max_ramp_s: float = 10.0


class PayloadRamp:
    """The payload mass [kg] at a control time [s], moving linearly to the requested one."""

    def __init__(self, limits: PayloadLimits | None = None):
        self.limits = limits or PayloadLimits()
        self._from_kg = 0.0
        self._to_kg = 0.0
        self._start_s = 0.0
        self._ramp_s = 0.0
        self._last_kg = 0.0
        self.position_base_m = np.zeros(3)

    def request(self, now_s: float, mass_kg: float, position_base_m, ramp_s: float) -> None:
        """Move to `mass_kg` at `position_base_m` (base_link [m]) over `ramp_s` from `now_s`
        (starting from the mass in effect now). Raises PayloadRampError on bad values."""
        lim = self.limits
        position = np.asarray(position_base_m, dtype=float)
        if not math.isfinite(now_s):
            raise PayloadRampError("no control time yet (sensor data needed)")
        if not (math.isfinite(mass_kg) and 0.0 <= mass_kg <= lim.max_mass_kg):
            raise PayloadRampError(f"mass must be within 0 .. {lim.max_mass_kg} kg, got "
                                   f"{mass_kg}")
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise PayloadRampError("position: 3 finite values [m] needed")
        if np.linalg.norm(position) > lim.max_distance_m:
            raise PayloadRampError(f"position {np.linalg.norm(position):.2f} m from the axle: "
                                   f"more than {lim.max_distance_m} m")
        if not (math.isfinite(ramp_s) and 0.0 <= ramp_s <= lim.max_ramp_s):
            raise PayloadRampError(f"ramp must be within 0 .. {lim.max_ramp_s} s, got {ramp_s}")
        self._from_kg = self._last_kg
        self._to_kg = float(mass_kg)
        self._start_s = float(now_s)
        self._ramp_s = float(ramp_s)
        self.position_base_m = position.copy()

    def mass_at(self, now_s: float) -> float:
        """The mass in effect at `now_s` [kg] (the requested one once the ramp is over, or
        when `now_s` lies before the ramp's start: the control clock restarted)."""
        if self._ramp_s <= 0.0 or not self._start_s <= now_s < self._start_s + self._ramp_s:
            fraction = 1.0
        else:
            fraction = (now_s - self._start_s) / self._ramp_s
        self._last_kg = self._from_kg + fraction * (self._to_kg - self._from_kg)
        return self._last_kg

    @property
    def target_kg(self) -> float:
        return self._to_kg
