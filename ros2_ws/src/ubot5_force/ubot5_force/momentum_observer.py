"""Generalized-momentum observer of external joint torques (De Luca; KDL's
ChainExternalWrenchEstimator is the public reference implementation).

With p = M(q) qd the generalized momentum, the rigid-body dynamics
M qdd + C qd + g = tau + tau_ext give dp/dt = tau + C^T qd - g + tau_ext. The residual

    r(t) = K (p(t) - p(0) - integral_0^t (tau + C^T qd - g + r) ds)

obeys dr/dt = K (tau_ext - r): a first-order low-pass estimate of tau_ext with bandwidth K
[rad/s] per joint, that needs no joint acceleration and holds while the arm moves (the static
estimate f = pinv(J^T)(g - tau) is only right at rest).

Rows: the identity dp/dt = ... holds row by row, so the observer may run on a subset of the
joints (the arm rows) using the full M, C, g and qd: no torques of the other joints are
needed. Everything unmodelled in tau (friction, current-sense errors, transmission losses)
shows up in r as "external" torque, like in any momentum observer.

Discretisation: explicit Euler on the integral with the previous residual (as KDL does).
Stable for K dt < 2; at 500 Hz and K = 50 /s, K dt = 0.1.
"""

from __future__ import annotations

import numpy as np


class MomentumObserverError(ValueError):
    """Bad observer input (non-finite values, wrong sizes, bad gain or time step)."""


class MomentumObserver:
    """Residual r ~ tau_ext on `n` joint rows. ROS-free, SI units."""

    def __init__(self, n: int, gain_per_s=50.0, max_dt_s: float = 0.1):
        gain = np.broadcast_to(np.asarray(gain_per_s, dtype=float), (n,)).copy()
        if not np.isfinite(gain).all() or np.any(gain <= 0):
            raise MomentumObserverError("observer gain must be positive and finite")
        self.n = n
        self.gain = gain
        self.max_dt_s = float(max_dt_s)
        self.residual = np.zeros(n)
        self._integral = np.zeros(n)
        self._p0 = np.zeros(n)
        self._started = False

    @property
    def started(self) -> bool:
        return self._started

    def reset(self, momentum=None) -> None:
        """Restart: r = 0 and p(0) = `momentum` (the next update's momentum if None)."""
        self.residual[:] = 0.0
        self._integral[:] = 0.0
        if momentum is None:
            self._started = False
        else:
            self._p0[:] = momentum
            self._started = True

    def update(self, dt_s: float, momentum, torque, coriolis_t_qd, gravity) -> np.ndarray:
        """One step: `momentum` p = (M qd)[rows], `torque` the applied joint torques tau,
        `coriolis_t_qd` (C^T qd)[rows], `gravity` g[rows]. Returns r (the observer's array).

        A gap longer than `max_dt_s` (or a non-positive step) restarts the observer at the
        current momentum instead of integrating across it.
        """
        if not self._started or not (0.0 < dt_s <= self.max_dt_s):
            self.reset(momentum)
            return self.residual
        self._integral += (torque + coriolis_t_qd - gravity + self.residual) * dt_s
        np.multiply(self.gain, momentum - self._p0 - self._integral, out=self.residual)
        return self.residual
