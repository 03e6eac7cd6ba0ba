"""The production harmonic-function solver: exact, in log space, no iteration tolerance.

The thesis's potential u (1 on obstacles, 0 on goals) equals 1 - phi, where phi is the
probability that a random walk from a cell reaches a goal before an obstacle. Down a long
corridor phi decays geometrically (by up to 2 - sqrt(3) per cell in a one-cell corridor), so
u rounds to exactly 1 within a few metres and phi itself underflows float64 (1e-308) in a
long maze: flat regions with no descent direction. This solver returns log(phi) instead,
accurate relative to phi everywhere, however small phi gets.

Method. The free cells connected to a goal are solved exactly by one factorisation of the
discrete Laplacian: a banded Cholesky factorisation (LAPACK dpbsv) over the bounding box of
the unknowns when the box is narrow (bandwidth <= BANDED_MAX_WIDTH cells; the thesis's 75 x 75
grid), else a sparse LU (SuperLU, minimum-degree ordering). The Laplacian is an M-matrix, so
its triangular factors are M-matrices and forward and back substitution with the
non-negative right-hand side add only non-negative terms: the computed phi is accurate
component by component, not just in norm, down to the float64 underflow. Cells whose phi
underflows (below PEEL_THRESHOLD of the largest boundary value) are solved again as their
own Dirichlet problem, their boundary being the cells already known (exactly, in log form),
rescaled so that the largest boundary value is 1; each such level reaches another ~575
natural-log units (250 decades) further down. Unreachable cells (no path to any goal) are
found by connected-component labelling before any solve, so "no path" costs no more than a
path.

No absolute tolerance anywhere: there is no iteration to stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy import ndimage
from scipy.linalg.lapack import dpbsv

from ubot5_planner.occupancy_grid import FREE, GOAL

PEEL_THRESHOLD = 1e-250
BANDED_MAX_WIDTH = 110
_FOUR = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)


class SolverError(RuntimeError):
    """The linear solve failed (should not happen for a valid grid)."""


@dataclass
class LogPotential:
    """Natural log of phi = 1 - u per cell: 0 on goals, -inf on obstacles and on free cells
    with no path to a goal. `levels`: how many exact solves it took (1 unless phi
    underflowed float64)."""

    log_phi: np.ndarray
    reachable: np.ndarray
    levels: int
    unknowns: int

    def log10_phi(self) -> np.ndarray:
        return self.log_phi / math.log(10.0)

    def has_path_from(self, row: int, col: int) -> bool:
        return bool(self.reachable[row, col])


def _neighbour_offsets(nx: int) -> tuple[int, ...]:
    return (1, -1, nx, -nx)


def solve_log_potential(labels: np.ndarray) -> LogPotential:
    """log(phi) for a labelled grid (see occupancy_grid); the border must be non-free."""
    labels = np.asarray(labels)
    ny, nx = labels.shape
    log_phi = np.full(labels.shape, -np.inf)
    goal = labels == GOAL
    log_phi[goal] = 0.0
    passable = (labels == FREE) | goal
    components, _ = ndimage.label(passable, structure=_FOUR)
    goal_components = np.unique(components[goal])
    goal_components = goal_components[goal_components > 0]
    reachable = np.isin(components, goal_components) & (labels == FREE)
    flat_log = log_phi.ravel()
    unknown = np.flatnonzero(reachable.ravel())
    result = LogPotential(log_phi, reachable, 0, int(unknown.size))
    if unknown.size == 0:
        return result
    offsets = _neighbour_offsets(nx)
    while unknown.size:
        result.levels += 1
        solved = _solve_level(flat_log, unknown, offsets, labels.shape)
        if solved.size == 0:
            raise SolverError("no progress resolving the underflow region")
        unknown = np.setdiff1d(unknown, solved, assume_unique=True)
    return result


def _solve_level(flat_log: np.ndarray, unknown: np.ndarray, offsets, shape) -> np.ndarray:
    """One exact Dirichlet solve on `unknown` cells with the known cells as boundary; writes
    the accurately resolved cells into `flat_log` and returns their indices."""
    size = shape[0] * shape[1]
    count = unknown.size
    index = np.full(size, -1, dtype=np.int64)
    index[unknown] = np.arange(count)
    neighbours = np.stack([unknown + d for d in offsets])  # border is never unknown
    known_log = flat_log[neighbours]
    known = np.isfinite(known_log) & (index[neighbours] < 0)
    scale = float(known_log[known].max())
    rhs = np.exp(np.where(known, known_log - scale, -np.inf)).sum(0)
    inner = index[neighbours]
    rows, cols = np.divmod(unknown, shape[1])
    r0, c0 = rows.min(), cols.min()
    height, width = rows.max() - r0 + 1, cols.max() - c0 + 1
    if min(height, width) <= BANDED_MAX_WIDTH:
        phi = _banded_solve(rows - r0, cols - c0, height, width, inner, rhs)
    else:
        phi = _sparse_solve(inner, rhs)
    good = phi > PEEL_THRESHOLD
    flat_log[unknown[good]] = np.log(phi[good]) + scale
    return unknown[good]


def _banded_solve(rows, cols, height, width, inner, rhs) -> np.ndarray:
    """Cholesky of the Laplacian over the box (unknowns only coupled; other cells identity),
    ordered along the box's longer side so the bandwidth is the shorter one."""
    if width > height:
        rows, cols, height, width = cols, rows, width, height
        inner = inner[[2, 3, 0, 1]]  # offsets (+1, -1, +nx, -nx): swap the axes
    position = rows * width + cols
    n = height * width
    band = np.zeros((width + 1, n))
    band[width, :] = 1.0
    band[width, position] = 4.0
    right, up = inner[0], inner[2]
    has_right, has_up = right >= 0, up >= 0
    # upper storage: A[i, j] (i < j) at band[width + i - j, j]
    band[width - 1, position[has_right] + 1] = -1.0
    band[0, position[has_up] + width] = -1.0
    b = np.zeros(n)
    b[position] = rhs
    _, x, info = dpbsv(band, b, lower=0, overwrite_ab=1, overwrite_b=1)
    if info != 0:
        raise SolverError(f"banded Cholesky failed (info {info})")
    return x[position]


def _sparse_solve(inner, rhs) -> np.ndarray:
    count = rhs.size
    coupled = inner >= 0
    rows = np.concatenate([np.arange(count), np.nonzero(coupled)[1]])
    cols = np.concatenate([np.arange(count), inner[coupled]])
    vals = np.concatenate([np.full(count, 4.0), np.full(int(coupled.sum()), -1.0)])
    matrix = sp.csc_matrix((vals, (rows, cols)), shape=(count, count))
    try:
        lu = spla.splu(matrix, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError as exc:
        raise SolverError(f"sparse LU failed: {exc}") from exc
    return lu.solve(rhs)
