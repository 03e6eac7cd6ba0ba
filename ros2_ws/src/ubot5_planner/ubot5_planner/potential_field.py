"""The continuous potential over the grid: bilinear interpolation, the steepest-descent
direction from any position, and the streamline to a goal (thesis 5.1).

Works on log(phi) (harmonic_solver): around a position only ratios of phi matter, so the
four corner values are normalised by their largest before interpolating, which keeps full
precision however small phi is. "Descent" is descent of the thesis's potential u = 1 - phi,
i.e. ascent of phi. Positions are in the grid frame [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubot5_planner.harmonic_solver import LogPotential
from ubot5_planner.occupancy_grid import GOAL, GridGeometry

_NEIGHBOURHOOD_CELLS = 2
_SEARCH_LIMIT_CELLS = 12


class NoPathError(RuntimeError):
    """No goal is reachable from the position."""


@dataclass(frozen=True)
class Direction:
    """Unit descent direction in the grid frame, and how it was found ("gradient" of the
    bilinear interpolation, "smooth" from `smooth_descent_direction`, or "search" of the
    neighbourhood when the gradient vanishes)."""

    x: float
    y: float
    method: str

    @property
    def heading_rad(self) -> float:
        return math.atan2(self.y, self.x)


class PotentialField:
    def __init__(self, geometry: GridGeometry, potential: LogPotential, labels: np.ndarray):
        if potential.log_phi.shape != geometry.shape:
            raise ValueError("potential and grid shapes differ")
        self.geometry = geometry
        self.potential = potential
        self.log_phi = potential.log_phi
        self.labels = labels
        self._goal = labels == GOAL

    # -- queries -----------------------------------------------------------------------------
    def _patch(self, x_m: float, y_m: float) -> tuple[int, int, float, float]:
        """The bilinear patch at a position: its lower-left cell (row, col) and the
        position's fractions (tx, ty) across it."""
        g = self.geometry
        fx = (x_m - g.origin_x_m) / g.resolution_m - 0.5
        fy = (y_m - g.origin_y_m) / g.resolution_m - 0.5
        c0 = int(np.clip(math.floor(fx), 0, g.nx - 2))
        r0 = int(np.clip(math.floor(fy), 0, g.ny - 2))
        return r0, c0, float(np.clip(fx - c0, 0.0, 1.0)), float(np.clip(fy - r0, 0.0, 1.0))

    def _corners(self, x_m: float, y_m: float):
        r0, c0, tx, ty = self._patch(x_m, y_m)
        return r0, c0, tx, ty, self.log_phi[r0:r0 + 2, c0:c0 + 2]

    def log_phi_at(self, x_m: float, y_m: float) -> float:
        """log(phi) of the bilinear interpolation at a position (-inf among obstacles)."""
        _, _, tx, ty, corners = self._corners(x_m, y_m)
        top = corners.max()
        if not math.isfinite(top):
            return -math.inf
        w = np.exp(corners - top)
        value = ((1 - ty) * ((1 - tx) * w[0, 0] + tx * w[0, 1])
                 + ty * ((1 - tx) * w[1, 0] + tx * w[1, 1]))
        return math.log(value) + top if value > 0 else -math.inf

    def reachable_from(self, x_m: float, y_m: float) -> bool:
        """Whether a goal can be reached from here (the cell or a neighbour connects)."""
        return self._best_nearby(x_m, y_m) is not None

    def descent_direction(self, x_m: float, y_m: float) -> Direction:
        """Steepest descent of u (ascent of phi) at a position; raises NoPathError."""
        _, _, tx, ty, corners = self._corners(x_m, y_m)
        top = corners.max()
        if math.isfinite(top):
            w = np.exp(corners - top)
            gx = (1 - ty) * (w[0, 1] - w[0, 0]) + ty * (w[1, 1] - w[1, 0])
            gy = (1 - tx) * (w[1, 0] - w[0, 0]) + tx * (w[1, 1] - w[0, 1])
            norm = math.hypot(gx, gy)
            if norm > 1e-9:
                return Direction(gx / norm, gy / norm, "gradient")
        best = self._best_nearby(x_m, y_m)
        if best is None:
            raise NoPathError(f"no goal reachable from ({x_m:.2f}, {y_m:.2f}) m")
        bx, by = self.geometry.centre_of(*best)
        dx, dy = bx - x_m, by - y_m
        norm = math.hypot(dx, dy)
        if norm < 1e-12:
            raise NoPathError("at a cell with no higher neighbour")
        return Direction(dx / norm, dy / norm, "search")

    def smooth_descent_direction(self, x_m: float, y_m: float) -> Direction:
        """Steepest descent of u from a gradient continuous in position: central differences
        of phi at the four cells around the position, interpolated bilinearly (method
        "smooth"); where they cancel, `descent_direction`. Raises NoPathError.

        The bilinear interpolation's own gradient jumps where its patches meet (the
        cell-centre lines): on the floor of a narrow valley the directions either side point
        at each other and barely along it, and a robot steering by them turned back and
        forth on the spot (maze 10, README issue 6)."""
        g = self.geometry
        r0, c0, tx, ty = self._patch(x_m, y_m)
        rows = np.clip(np.arange(r0 - 1, r0 + 3), 0, g.ny - 1)
        cols = np.clip(np.arange(c0 - 1, c0 + 3), 0, g.nx - 1)
        block = self.log_phi[np.ix_(rows, cols)]  # 4 x 4 around the patch's 2 x 2 cells
        top = block.max()
        if math.isfinite(top):
            w = np.exp(block - top)  # phi / its largest value here: 0 on obstacles
            gx = 0.5 * (w[1:3, 2:4] - w[1:3, 0:2])  # at the 2 x 2 cells, [row, col]
            gy = 0.5 * (w[2:4, 1:3] - w[0:2, 1:3])
            weights = np.array([[(1 - ty) * (1 - tx), (1 - ty) * tx],
                                [ty * (1 - tx), ty * tx]])
            sx, sy = float((weights * gx).sum()), float((weights * gy).sum())
            norm = math.hypot(sx, sy)
            if norm > 1e-9:
                return Direction(sx / norm, sy / norm, "smooth")
        return self.descent_direction(x_m, y_m)

    def _cell(self, x_m: float, y_m: float) -> tuple[int, int]:
        g = self.geometry
        col = int(np.clip(math.floor((x_m - g.origin_x_m) / g.resolution_m), 0, g.nx - 1))
        row = int(np.clip(math.floor((y_m - g.origin_y_m) / g.resolution_m), 0, g.ny - 1))
        return row, col

    def _best_nearby(self, x_m: float, y_m: float):
        """The highest-phi cell within a neighbourhood that grows (up to
        `_SEARCH_LIMIT_CELLS`) until it holds a reachable cell better than this one."""
        g = self.geometry
        row, col = self._cell(x_m, y_m)
        here = self.log_phi[row, col]
        for k in range(_NEIGHBOURHOOD_CELLS, _SEARCH_LIMIT_CELLS + 1):
            r0, r1 = max(row - k, 0), min(row + k + 1, g.ny)
            c0, c1 = max(col - k, 0), min(col + k + 1, g.nx)
            patch = self.log_phi[r0:r1, c0:c1]
            best = np.unravel_index(int(np.argmax(patch)), patch.shape)
            if patch[best] > here:
                return r0 + int(best[0]), c0 + int(best[1])
            if math.isfinite(here):
                return None
        return None

    def _best_neighbour(self, row: int, col: int):
        """The 8-neighbour with the highest phi, above this cell's (no corner cutting)."""
        best, best_value = None, self.log_phi[row, col]
        passable = np.isfinite(self.log_phi)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                r, c = row + dr, col + dc
                if (dr == dc == 0) or not (0 <= r < self.geometry.ny
                                           and 0 <= c < self.geometry.nx):
                    continue
                if dr and dc and not (passable[row, c] and passable[r, col]):
                    continue
                if self.log_phi[r, c] > best_value:
                    best, best_value = (r, c), self.log_phi[r, c]
        return best

    def _passable(self, x_m: float, y_m: float) -> bool:
        return bool(np.isfinite(self.log_phi[self._cell(x_m, y_m)]))

    def at_goal(self, x_m: float, y_m: float) -> bool:
        if not self.geometry.contains(x_m, y_m):
            return False
        return bool(self._goal[self.geometry.cell_of(x_m, y_m)])

    def streamline(self, x_m: float, y_m: float, step_m: float | None = None,
                   max_length_m: float | None = None) -> np.ndarray:
        """Points [m] (N x 2) from the position along steepest descent into a goal cell;
        raises NoPathError when no goal is reachable or the line does not get there."""
        g = self.geometry
        step = step_m or 0.5 * g.resolution_m
        limit = max_length_m or 4.0 * (g.size_x_m + g.size_y_m) * max(
            1.0, 0.1 * g.nx * g.ny * g.resolution_m ** 2)
        points = [(x_m, y_m)]
        x, y = x_m, y_m
        value = self.log_phi_at(x, y)
        travelled = 0.0
        while travelled < limit:
            if self.at_goal(x, y):
                return np.array(points)
            d = self.descent_direction(x, y)
            nx_, ny_ = x + step * d.x, y + step * d.y
            new_value = self.log_phi_at(nx_, ny_)
            if not (new_value > value and self._passable(nx_, ny_)):
                # The step overshot a ridge of the interpolation or cut an obstacle's corner:
                # go to the best neighbouring cell centre instead (the discrete function has
                # no local maxima of phi, so this always climbs).
                here = self._cell(x, y)
                best = (self._best_neighbour(*here) if self._passable(x, y)
                        else self._best_nearby(x, y))
                if best is None:
                    raise NoPathError(f"streamline stuck at ({x:.2f}, {y:.2f}) m")
                nx_, ny_ = g.centre_of(*best)
                new_value = self.log_phi_at(nx_, ny_)
            travelled += math.hypot(nx_ - x, ny_ - y)
            x, y, value = nx_, ny_, new_value
            points.append((x, y))
        raise NoPathError(f"streamline longer than {limit:.1f} m")
