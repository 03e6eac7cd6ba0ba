"""When a held object's mass goes to the balance controller, and when it is taken back; ROS-free.

A balancing robot must lean back to carry an object ahead of its axle. The grasp node tells
the balance node (`balance/set_payload`, ubot5_interfaces/SetPayload) the object's mass as
the goal gives it, at the hands, from the lift's start on: ramped in over `ramp_s` (the
bucket leaves its support within a fraction of a second of the lift's start, and a step in
the model's equilibrium would throw the base), the point re-sent when the hands move (with
the ramp time that is left, so a point update does not finish the ramp at once), and 0 kg
at once when the grasp leaves the phases in which it holds the object (set down, release,
failure, cancel). This is what the balancing grasp experiment does in-process
(`load_model="given"`, experiments/ubot5_experiments/grasp_balance_harness.py).

`PayloadHandoff.update` is called every grasp-machine step with the machine's phase and both
hands' positions; it returns the request to send, if any.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# The grasp machine's phases in which the hands carry the object (the lift takes it up).
HELD_PHASES = ("lift", "hold", "holding")


class PayloadHandoffError(ValueError):
    """A mass, ramp, distance or hand position that is not usable."""


@dataclass(frozen=True)
class PayloadRequest:
    """One `balance/set_payload` request: `mass_kg` [kg] at `position_base_m` (base_link)
    [m], reached over `ramp_s` [s] of control time (0: at once)."""

    mass_kg: float
    position_base_m: np.ndarray
    ramp_s: float


class PayloadHandoff:
    """One object's mass handed to the balance model while the grasp holds it.

    `ramp_s` [s]: how long the mass takes to come in from the lift's start;
    `move_threshold_m` [m]: the hands' midpoint moved this far from the point last sent
    re-sends it."""

    def __init__(self, ramp_s: float = 1.0, move_threshold_m: float = 0.02):
        if not (math.isfinite(ramp_s) and ramp_s >= 0.0):
            raise PayloadHandoffError(f"payload ramp must be >= 0 s, got {ramp_s!r}")
        if not (math.isfinite(move_threshold_m) and move_threshold_m > 0.0):
            raise PayloadHandoffError(f"payload move threshold must be > 0 m, got "
                                      f"{move_threshold_m!r}")
        self.ramp_s = float(ramp_s)
        self.move_threshold_m = float(move_threshold_m)
        self._mass_kg = 0.0
        self._sent_point: np.ndarray | None = None  # not None: a mass is in the model
        self._ramp_start_s = 0.0

    def begin(self, mass_kg: float) -> None:
        """A new goal: its object's mass [kg] (0: not given, nothing is sent)."""
        if not (math.isfinite(mass_kg) and mass_kg >= 0.0):
            raise PayloadHandoffError(f"object mass must be >= 0 kg, got {mass_kg!r}")
        self._mass_kg = float(mass_kg)

    @property
    def in_model(self) -> bool:
        """A mass has been sent and not yet taken back."""
        return self._sent_point is not None

    def update(self, t_s: float, phase: str, hands_base_m) -> PayloadRequest | None:
        """The request due now [s] for the machine's `phase` and the hands' positions
        ((2, 3) [m], base_link), or None."""
        holding = phase in HELD_PHASES
        if not holding:
            if self._sent_point is None:
                return None
            point, self._sent_point = self._sent_point, None
            return PayloadRequest(0.0, point, 0.0)
        if self._mass_kg <= 0.0:
            return None
        hands = np.asarray(hands_base_m, dtype=float)
        if hands.shape != (2, 3) or not np.all(np.isfinite(hands)):
            raise PayloadHandoffError(f"hand positions must be two finite 3-vectors, got "
                                      f"{hands_base_m!r}")
        point = hands.mean(axis=0)
        if self._sent_point is None:
            self._sent_point, self._ramp_start_s = point, float(t_s)
            return PayloadRequest(self._mass_kg, point.copy(), self.ramp_s)
        if np.linalg.norm(point - self._sent_point) < self.move_threshold_m:
            return None
        self._sent_point = point
        left = max(0.0, self.ramp_s - (float(t_s) - self._ramp_start_s))
        return PayloadRequest(self._mass_kg, point.copy(), left)
