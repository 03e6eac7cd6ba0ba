"""The production harmonic-function solver: exact, in log space, no iteration tolerance.

The thesis's potential u (1 on obstacles, 0 on goals) equals 1 - phi, where phi is the
probability that a random walk from a cell reaches a goal before an obstacle. Down a long
corridor phi decays geometrically (by up to 2 - sqrt(3) per cell in a one-cell corridor), so
u rounds to exactly 1 within a few metres and phi itself underflows float64 (1e-308) in a
long maze: flat regions with no descent direction. This solver returns log(phi) instead,
accurate relative to phi everywhere, however small phi gets.

Method. The free cells connected to a goal are solved exactly by one factorisation of the
discrete Laplacian: a banded Cholesky factorisation (LAPACK dpbtrf) over the bounding box of
the unknowns when the box is narrow (bandwidth <= BANDED_MAX_WIDTH cells; the thesis's 75 x 75
grid), else a sparse LU (SuperLU, minimum-degree ordering). The Laplacian is an M-matrix, so
its triangular factors are M-matrices and forward and back substitution with the
non-negative right-hand side add only non-negative terms: the computed phi is accurate
component by component, not just in norm, down to the float64 underflow. Cells whose phi
underflows (below PEEL_THRESHOLD of the largest boundary value) are solved again as their
own Dirichlet problem, their boundary being the cells already known (exactly, in log form),
rescaled so that the largest boundary value is 1; each such level reaches another ~575
natural-log units (250 decades) further down. The first level solves every connected
cell; each further level solves only a window: the unknown
cells within WINDOW_CELLS steps of the known ones, the rest held at 0 (a lower bound). A
second right-hand side gives the harmonic measure w of that cut, which bounds what the cut
can add (phi <= 1 there after rescaling); a cell is accepted only when w < CUT_RATIO x phi,
so the window changes nothing at float64 precision, and each level stays small however
long the maze. Unreachable cells (no path to any goal) are
found by connected-component labelling before any solve, so "no path" costs no more than a
path.

Re-solves after a bump reuse the last banded factor (`FactorCache`): with A = U^T U and
the rows of A before elimination position p unchanged, the rows of U before p are unchanged
too, and the rest is the Cholesky factor of the Schur complement A22 - U12^T U12 (U12 is
non-zero only in a bandwidth x bandwidth block), the same arithmetic the full factorisation
does, so the same M-matrix sign argument holds. A bump half-way down the grid re-factors
half of it.

The sparse LU uses SuperLU's panel size 4 (its default 10 fills more columns per panel than
these 5-point Laplacians' supernodes use: ~25 % faster on 300 x 300).

No absolute tolerance anywhere: there is no iteration to stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy import ndimage
from scipy.linalg.lapack import dpbtrf, dpbtrs
from scipy.sparse.csgraph import dijkstra

from ubot5_planner.occupancy_grid import FREE, GOAL

PEEL_THRESHOLD = 1e-250
WINDOW_CELLS = 2048
CUT_RATIO = 1e-17
BANDED_MAX_WIDTH = 110
SUPERLU_PANEL_SIZE = 4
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


@dataclass
class _BandedFactor:
    key: tuple
    unknown: np.ndarray  # which positions of the box are unknowns (the rest: identity rows)
    factor_band: np.ndarray  # U with A = U^T U, upper band storage: U[i, j] at [w + i - j, j]


class FactorCache:
    """The last first-level banded factorisation, for re-solves after local changes (bumps).
    `last_refactored_fraction`: the share of the elimination the last solve re-did (1 for a
    full factorisation, 0 when the matrix had not changed)."""

    def __init__(self):
        self._banded: _BandedFactor | None = None
        self.last_refactored_fraction = math.nan

    def clear(self) -> None:
        self._banded = None

    def factor(self, key: tuple, unknown: np.ndarray, band: np.ndarray) -> np.ndarray:
        """U for the band matrix `band` (upper storage) of the box whose unknowns are
        `unknown` (in the elimination order), reusing the rows of the cached U that the
        change left valid: a changed cell c changes rows c - w ... c of A, so the rows before
        the first changed cell minus the bandwidth w keep their factor."""
        old, self._banded = self._banded, None
        width, n = band.shape[0] - 1, band.shape[1]
        start = 0
        if old is not None and old.key == key and old.unknown.shape == unknown.shape:
            changed = np.flatnonzero(old.unknown != unknown)
            start = n if changed.size == 0 else int(changed[0]) - width
        if start >= n:
            factor = old.factor_band
        elif start > width:
            factor = _refactor_tail(old.factor_band, band, start, width)
        else:
            factor = _cholesky_band(band)
            start = 0
        self.last_refactored_fraction = (n - start) / n
        self._banded = _BandedFactor(key, unknown, factor)
        return factor


def _cholesky_band(band: np.ndarray) -> np.ndarray:
    factor, info = dpbtrf(band, lower=0, overwrite_ab=1)
    if info != 0:
        raise SolverError(f"banded Cholesky failed (info {info})")
    return factor


def _refactor_tail(factor: np.ndarray, band: np.ndarray, start: int, width: int) -> np.ndarray:
    """U for `band` whose rows before `start` equal those the cached `factor` came from
    (updated in place)."""
    tail = band[:, start:]  # Fortran order: a contiguous view, factored in place
    slot, col = np.indices((width + 1, width))
    inside = slot + col >= width  # in the first w columns: rows >= start only
    head = tail[:, :width]
    head[~inside] = 0.0
    a, b = np.tril_indices(width)  # U12[a, b]: row start - width + a, column start + b
    coupling = np.zeros((width, width))
    coupling[a, b] = factor[a - b, start + b]
    schur = coupling.T @ coupling  # what rows < start subtract from A22's leading block
    r, c = np.triu_indices(width)
    tail[width + r - c, c] -= schur[r, c]
    tail = _cholesky_band(tail)
    factor[:, start + width:] = tail[:, width:]
    block = factor[:, start:start + width]
    block[inside] = tail[:, :width][inside]
    return factor


def _neighbour_offsets(nx: int) -> tuple[int, ...]:
    return (1, -1, nx, -nx)


def solve_log_potential(labels: np.ndarray, cache: FactorCache | None = None) -> LogPotential:
    """log(phi) for a labelled grid (see occupancy_grid); the border must be non-free.
    `cache`: reuse the previous call's factorisation where the grid did not change."""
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
    steps = WINDOW_CELLS
    while unknown.size:
        result.levels += 1
        window, cut = ((unknown, None) if result.levels == 1 else
                       _window(flat_log, unknown, offsets, labels.size, steps))
        solved, underflow = _solve_level(flat_log, window, offsets, labels.shape, cut,
                                         cache if result.levels == 1 else None)
        if cut is not None and not underflow:
            steps *= 4  # phi decays slowly here: the window, not float64, limited the level
        if solved.size == 0 and cut is not None:
            solved, _ = _solve_level(flat_log, unknown, offsets, labels.shape, None)
        if solved.size == 0:
            raise SolverError("no progress resolving the underflow region")
        unknown = np.setdiff1d(unknown, solved, assume_unique=True)
    return result


def _window(flat_log: np.ndarray, unknown: np.ndarray, offsets, size: int, steps: int):
    """The unknown cells within `steps` steps (through unknown cells) of a known cell, and a
    mask of the unknown cells left out (None when none is)."""
    count = unknown.size
    if count <= steps:
        return unknown, None
    index = np.full(size, -1, dtype=np.int64)
    index[unknown] = np.arange(count)
    neighbours = np.stack([unknown + d for d in offsets])
    inner = index[neighbours]
    seeds = np.flatnonzero((np.isfinite(flat_log[neighbours]) & (inner < 0)).any(0))
    coupled = inner >= 0
    graph = sp.csr_matrix((np.ones(int(coupled.sum())), (np.nonzero(coupled)[1],
                                                         inner[coupled])), shape=(count, count))
    inside = np.isfinite(dijkstra(graph, indices=seeds, min_only=True, limit=steps))
    if inside.all():
        return unknown, None
    cut = np.zeros(size, dtype=bool)
    cut[unknown[~inside]] = True
    return unknown[inside], cut


def _solve_level(flat_log: np.ndarray, unknown: np.ndarray, offsets, shape,
                 cut: np.ndarray | None, cache: FactorCache | None = None
                 ) -> tuple[np.ndarray, bool]:
    """One exact Dirichlet solve on `unknown` cells with the known cells as boundary (and the
    `cut` cells at 0, bounded through their harmonic measure); writes the accurately resolved
    cells into `flat_log`; returns their indices and whether some cell fell below the float64
    range."""
    size = shape[0] * shape[1]
    count = unknown.size
    index = np.full(size, -1, dtype=np.int64)
    index[unknown] = np.arange(count)
    neighbours = np.stack([unknown + d for d in offsets])  # border is never unknown
    known_log = flat_log[neighbours]
    known = np.isfinite(known_log) & (index[neighbours] < 0)
    scale = float(known_log[known].max())
    rhs = np.exp(np.where(known, known_log - scale, -np.inf)).sum(0)
    if cut is not None:
        rhs = np.stack([rhs, cut[neighbours].sum(0).astype(float)], axis=1)
    inner = index[neighbours]
    rows, cols = np.divmod(unknown, shape[1])
    r0, c0 = rows.min(), cols.min()
    height, width = rows.max() - r0 + 1, cols.max() - c0 + 1
    if min(height, width) <= BANDED_MAX_WIDTH:
        phi = _banded_solve(rows - r0, cols - c0, height, width, inner, rhs, cache,
                            (int(r0), int(c0), int(height), int(width)))
    else:
        phi = _sparse_solve(inner, rhs)
    if cut is not None:
        phi, measure = phi[:, 0], phi[:, 1]
        good = (phi > PEEL_THRESHOLD) & (measure < CUT_RATIO * phi)
    else:
        good = phi > PEEL_THRESHOLD
    flat_log[unknown[good]] = np.log(phi[good]) + scale
    return unknown[good], bool((phi <= PEEL_THRESHOLD).any())


def _banded_solve(rows, cols, height, width, inner, rhs, cache: FactorCache | None = None,
                  box: tuple = ()) -> np.ndarray:
    """Cholesky of the Laplacian over the box (unknowns only coupled; other cells identity),
    ordered along the box's longer side so the bandwidth is the shorter one."""
    if width > height:
        rows, cols, height, width = cols, rows, width, height
        inner = inner[[2, 3, 0, 1]]  # offsets (+1, -1, +nx, -nx): swap the axes
    position = rows * width + cols
    n = height * width
    band = np.zeros((width + 1, n), order="F")  # LAPACK layout: no copies
    band[width, :] = 1.0
    band[width, position] = 4.0
    right, up = inner[0], inner[2]
    has_right, has_up = right >= 0, up >= 0
    # upper storage: A[i, j] (i < j) at band[width + i - j, j]
    band[width - 1, position[has_right] + 1] = -1.0
    band[0, position[has_up] + width] = -1.0
    b = np.zeros((n,) + rhs.shape[1:])
    b[position] = rhs
    if cache is not None:
        unknown = np.zeros(n, dtype=bool)
        unknown[position] = True
        factor = cache.factor(box, unknown, band)
    else:
        factor = _cholesky_band(band)
    x, info = dpbtrs(factor, b, lower=0, overwrite_b=1)
    if info != 0:
        raise SolverError(f"banded Cholesky solve failed (info {info})")
    return x[position]


def _sparse_solve(inner, rhs) -> np.ndarray:
    count = rhs.shape[0]
    coupled = inner >= 0
    rows = np.concatenate([np.arange(count), np.nonzero(coupled)[1]])
    cols = np.concatenate([np.arange(count), inner[coupled]])
    vals = np.concatenate([np.full(count, 4.0), np.full(int(coupled.sum()), -1.0)])
    matrix = sp.csc_matrix((vals, (rows, cols)), shape=(count, count))
    try:
        lu = spla.splu(matrix, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       panel_size=SUPERLU_PANEL_SIZE, options={"SymmetricMode": True})
    except RuntimeError as exc:
        raise SolverError(f"sparse LU failed: {exc}") from exc
    return lu.solve(rhs)
