"""A log-space relaxation after Wray, Ruiken, Grupen and Zilberstein, "Log-space harmonic
function path planning" (IROS 2016): Gauss-Seidel sweeps (red-black) on log(phi) itself,
log phi_i <- log(sum_j phi_j / 4) by log-add-exp, so nothing underflows. Kept as the speed
reference the production solver must beat; it stops when no cell's log(phi) changes by more
than `tolerance` (a relative criterion in phi) or at `max_sweeps`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubot5_planner.occupancy_grid import FREE, GOAL


@dataclass
class LogSpaceResult:
    log_phi: np.ndarray
    sweeps: int
    converged: bool
    last_change: float


def solve_log_space(labels: np.ndarray, tolerance: float = 1e-9,
                    max_sweeps: int = 20000) -> LogSpaceResult:
    free = labels == FREE
    log_phi = np.full(labels.shape, -np.inf)
    log_phi[labels == GOAL] = 0.0
    rows, cols = np.indices(labels.shape)
    colours = [(free & ((rows + cols) % 2 == c))[1:-1, 1:-1] for c in (0, 1)]
    inner = log_phi[1:-1, 1:-1]
    log4 = math.log(4.0)
    change = math.inf
    for sweep in range(1, max_sweeps + 1):
        change = 0.0
        for mask in colours:
            new = np.logaddexp(np.logaddexp(log_phi[2:, 1:-1], log_phi[:-2, 1:-1]),
                               np.logaddexp(log_phi[1:-1, 2:], log_phi[1:-1, :-2])) - log4
            old = inner[mask]
            fresh = new[mask]
            with np.errstate(invalid="ignore"):
                delta = np.abs(fresh - old)
            delta[~np.isfinite(old) & np.isfinite(fresh)] = np.inf
            delta[~np.isfinite(fresh)] = 0.0
            change = max(change, float(delta.max()) if delta.size else 0.0)
            inner[mask] = fresh
        if change < tolerance:
            return LogSpaceResult(log_phi, sweep, True, change)
    return LogSpaceResult(log_phi, max_sweeps, False, change)
