"""The thesis's solver (section 5.1), kept as the reference: successive over-relaxation of
Laplace's equation, omega = 1.9, potential u = 1 on obstacles, border and start, u = 0 on
goals, iterated until the largest update falls below an absolute tolerance.

The sweep uses red-black ordering (the same SOR recurrence with every neighbour of a cell
of one colour from the other colour), so each half-sweep is one vectorised update.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ubot5_planner.occupancy_grid import FREE, GOAL


@dataclass
class SorResult:
    """u per cell (1 obstacles, 0 goals), iterations run, whether the tolerance was met."""

    potential: np.ndarray
    iterations: int
    converged: bool
    last_update: float


def solve_sor(labels: np.ndarray, omega: float = 1.9, tolerance: float = 1e-6,
              max_iterations: int = 20000, initial: np.ndarray | None = None) -> SorResult:
    """SOR on the labelled grid; free cells start at `initial` (default 1, the obstacle value)."""
    if not 0.0 < omega < 2.0:
        raise ValueError("omega must be in (0, 2)")
    free = labels == FREE
    u = np.ones(labels.shape) if initial is None else np.array(initial, dtype=float)
    u[labels == GOAL] = 0.0
    u[~free & (labels != GOAL)] = 1.0
    rows, cols = np.indices(labels.shape)
    colours = [free & ((rows + cols) % 2 == c) for c in (0, 1)]
    colours = [c[1:-1, 1:-1] for c in colours]  # border cells are never free
    inner = u[1:-1, 1:-1]
    last = np.inf
    for iteration in range(1, max_iterations + 1):
        last = 0.0
        for mask in colours:
            neighbours = u[2:, 1:-1] + u[:-2, 1:-1] + u[1:-1, 2:] + u[1:-1, :-2]
            update = omega / 4.0 * (neighbours - 4.0 * inner)
            update = np.where(mask, update, 0.0)
            inner += update
            last = max(last, float(np.abs(update).max()))
        if last < tolerance:
            return SorResult(u, iteration, True, last)
    return SorResult(u, max_iterations, False, last)
