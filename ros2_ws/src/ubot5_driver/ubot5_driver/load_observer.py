"""External load on a balancing robot's body from its own motion: a generalised-momentum
observer on the wheeled inverted pendulum (De Luca's momentum observer, as the force
estimator's, here for the base).

With q = [x, d] (axle travel [m], lean from the bare body's upright [rad]) the pendulum
(`PendulumParameters`, the body without any held object) has the momentum p = M(q) q' with
dp/dt = f(q, q', tau) + w: f = [tau / r, M l sin d (g - x' d') - tau] the modelled forces
(tau the total wheel torque [N m]) and w = [F, T] what the model does not hold, the forward
force [N] and the moment about the axle [N m] (positive pitching forward) of everything
outside it: an object in the hands (its weight m g ahead of the axle by x is T = m g x), a
push, a wall. The momentum needs no acceleration: w_hat = K (p - p(0) - integral(f + w_hat)
dt), a first-order low-pass of w with time constant 1 / K. Model errors (the wheel motors'
efficiency, the pitch estimate's offset, a posture's centre of mass) read as a steady
part of w: a user references w_hat where the load is known to be zero.

ROS-free; SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubot5_driver.balance_model import GRAVITY_M_S2, PendulumParameters


class LoadObserverError(ValueError):
    """A non-positive gain or time step, or NaN input."""


@dataclass(frozen=True)
class LoadEstimate:
    force_n: float  # forward force on the body [N]
    moment_nm: float  # moment about the axle, positive pitching forward [N m]


class LoadObserver:
    """`update()` once per control period with the pendulum's state and the wheel torque
    applied over the period just ended."""

    def __init__(self, gain_1_s: float):
        if not (math.isfinite(gain_1_s) and gain_1_s > 0.0):
            raise LoadObserverError(f"observer gain must be > 0 1/s, got {gain_1_s!r}")
        self.gain_1_s = float(gain_1_s)
        self.reset()

    def reset(self) -> None:
        self._integral: np.ndarray | None = None  # p(0) + integral(f + w_hat) dt
        self._estimate = np.zeros(2)

    @property
    def estimate(self) -> LoadEstimate:
        return LoadEstimate(float(self._estimate[0]), float(self._estimate[1]))

    def update(self, params: PendulumParameters, lean_rad: float, speed_m_s: float,
               lean_rate_rad_s: float, wheel_torque_nm: float, dt_s: float) -> LoadEstimate:
        """Lean from the bare body's upright [rad], axle speed [m/s], lean rate [rad/s], the
        total wheel torque of the period just ended [N m], its length [s]."""
        values = (lean_rad, speed_m_s, lean_rate_rad_s, wheel_torque_nm, dt_s)
        if not all(math.isfinite(v) for v in values):
            raise LoadObserverError("load observer: NaN/Inf rejected")
        if dt_s <= 0.0:
            raise LoadObserverError(f"time step must be > 0 s, got {dt_s!r}")
        m, lever, r = params.body_mass_kg, params.com_distance_m, params.wheel_radius_m
        momentum = params.mass_matrix(lean_rad) @ np.array([speed_m_s, lean_rate_rad_s])
        if self._integral is None:
            self._integral = momentum.copy()
            return self.estimate
        # dp/dt = dL/dq + generalised forces (the Lagrangian's cos d coupling).
        modelled = np.array([wheel_torque_nm / r,
                             m * lever * math.sin(lean_rad) * (GRAVITY_M_S2 - speed_m_s
                                                               * lean_rate_rad_s)
                             - wheel_torque_nm])
        self._integral += (modelled + self._estimate) * dt_s
        self._estimate = self.gain_1_s * (momentum - self._integral)
        return self.estimate
