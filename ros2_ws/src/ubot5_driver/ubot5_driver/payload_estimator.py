"""The mass a balancing robot carries in its hands, from the forces its hands sense.

Per hand the sensed force on the hand (e.g. minus the compliance controller's spring force),
gravity-aligned (z up), and the hand's position in base_link. The payload is the change of
the hands' total downward force since `start()` (what the hands carried before, e.g. their
own squeeze, is no load), divided by g, low-passed with `time_constant_s`, never negative;
it sits at the force-weighted mean of the hands' positions. The balance controller takes it
as a point mass (`BalanceController.set_payload`).

ROS-free; SI units.
"""

from __future__ import annotations

import math

import numpy as np

from ubot5_driver.balance_model import GRAVITY_M_S2, Payload


class PayloadEstimatorError(ValueError):
    """Bad input (NaN, wrong shapes, non-positive time step) or configuration."""


class PayloadEstimator:
    """Low-passed payload from the hands' sensed vertical forces."""

    def __init__(self, time_constant_s: float = 0.3, max_mass_kg: float = 10.0):
        if not (math.isfinite(time_constant_s) and time_constant_s > 0):
            raise PayloadEstimatorError("time_constant_s must be finite and > 0")
        if not (math.isfinite(max_mass_kg) and max_mass_kg > 0):
            raise PayloadEstimatorError("max_mass_kg must be finite and > 0")
        self.time_constant_s = float(time_constant_s)
        self.max_mass_kg = float(max_mass_kg)
        self.stop()

    @property
    def active(self) -> bool:
        return self._active

    def start(self) -> None:
        """The next update's forces are the reference (no load)."""
        self._active = True
        self._reference_n = None
        self._mass_kg = 0.0
        self._position_m = np.zeros(3)

    def stop(self) -> None:
        self._active = False
        self._reference_n = None
        self._mass_kg = 0.0
        self._position_m = np.zeros(3)

    def update(self, dt_s: float, forces_gravity_n, positions_base_m) -> Payload:
        """`forces_gravity_n`: (hands, 3) sensed forces on the hands, gravity-aligned [N];
        `positions_base_m`: (hands, 3) the hands in base_link [m]; `dt_s` since the last
        update [s]. Returns the payload (mass 0 while stopped)."""
        forces = np.asarray(forces_gravity_n, dtype=float)
        positions = np.asarray(positions_base_m, dtype=float)
        if forces.ndim != 2 or forces.shape[1] != 3 or positions.shape != forces.shape:
            raise PayloadEstimatorError("need (hands, 3) forces and positions")
        if not (np.all(np.isfinite(forces)) and np.all(np.isfinite(positions))):
            raise PayloadEstimatorError("NaN/Inf rejected")
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise PayloadEstimatorError("dt_s must be finite and > 0")
        if not self._active:
            return Payload(0.0, (0.0, 0.0, 0.0))
        down_n = -forces[:, 2]
        if self._reference_n is None:
            self._reference_n = down_n.copy()
            self._position_m = positions.mean(axis=0)
        carried = np.maximum(down_n - self._reference_n, 0.0)
        total = float(carried.sum())
        target_mass = min(total / GRAVITY_M_S2, self.max_mass_kg)
        target_position = (carried @ positions / total if total > 1e-6
                           else positions.mean(axis=0))
        alpha = 1.0 - math.exp(-dt_s / self.time_constant_s)
        self._mass_kg += alpha * (target_mass - self._mass_kg)
        self._position_m += alpha * (target_position - self._position_m)
        return Payload(self._mass_kg, tuple(float(v) for v in self._position_m))
