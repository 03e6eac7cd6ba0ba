"""The planner's environment model (thesis 5.2): a labelled occupancy grid over the floor.

Cell (row, col) covers x in [origin_x + col res, origin_x + (col + 1) res) and y in
[origin_y + row res, ...): row 0 is the lowest y, as in nav_msgs/OccupancyGrid. Labels:
FREE, BORDER (the grid's edge and obstacles known beforehand), SENSED (obstacles inserted
from bumps), GOAL, START. For the harmonic function, BORDER, SENSED and START cells are
Dirichlet boundaries at the high potential, GOAL cells at the low one (section 5.1: the
start cell "is kept at a high potential and is not freespace").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FREE, BORDER, SENSED, GOAL, START = 0, 1, 2, 3, 4
LABEL_NAMES = {FREE: "free", BORDER: "border", SENSED: "sensed", GOAL: "goal", START: "start"}
# nav_msgs/OccupancyGrid values (the planner's published contract).
OCCUPANCY_FREE, OCCUPANCY_KNOWN, OCCUPANCY_SENSED = 0, 100, 70


class GridError(ValueError):
    """Bad grid geometry, or a position outside the grid."""


@dataclass(frozen=True)
class GridGeometry:
    """Size [m], resolution [m / cell] and lower-left corner [m] in the grid frame."""

    size_x_m: float = 5.0
    size_y_m: float = 5.0
    resolution_m: float = 5.0 / 75
    origin_x_m: float = -2.5
    origin_y_m: float = -2.5

    def __post_init__(self):
        values = (self.size_x_m, self.size_y_m, self.resolution_m, self.origin_x_m,
                  self.origin_y_m)
        if not all(math.isfinite(v) for v in values):
            raise GridError("grid size, resolution and origin must be finite")
        if self.resolution_m <= 0 or self.size_x_m <= 0 or self.size_y_m <= 0:
            raise GridError("grid size and resolution must be positive")
        if min(self.nx, self.ny) < 3:
            raise GridError("the grid needs at least 3 x 3 cells")
        if self.nx * self.ny > 4_000_000:
            raise GridError(f"{self.nx} x {self.ny} cells is more than the planner handles")

    @property
    def nx(self) -> int:
        return max(1, int(round(self.size_x_m / self.resolution_m)))

    @property
    def ny(self) -> int:
        return max(1, int(round(self.size_y_m / self.resolution_m)))

    @property
    def shape(self) -> tuple[int, int]:
        return self.ny, self.nx

    def cell_of(self, x_m: float, y_m: float) -> tuple[int, int]:
        """(row, col) of the cell holding a point; raises GridError outside the grid."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            raise GridError("position must be finite")
        col = math.floor((x_m - self.origin_x_m) / self.resolution_m)
        row = math.floor((y_m - self.origin_y_m) / self.resolution_m)
        if not (0 <= row < self.ny and 0 <= col < self.nx):
            raise GridError(f"({x_m:.3f}, {y_m:.3f}) m is outside the grid")
        return row, col

    def contains(self, x_m: float, y_m: float) -> bool:
        try:
            self.cell_of(x_m, y_m)
        except GridError:
            return False
        return True

    def centre_of(self, row: int, col: int) -> tuple[float, float]:
        """Centre of a cell [m]."""
        return (self.origin_x_m + (col + 0.5) * self.resolution_m,
                self.origin_y_m + (row + 0.5) * self.resolution_m)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x [m] of every column centre and y [m] of every row centre."""
        return (self.origin_x_m + (np.arange(self.nx) + 0.5) * self.resolution_m,
                self.origin_y_m + (np.arange(self.ny) + 0.5) * self.resolution_m)


class OccupancyGrid:
    """Labels per cell; border cells are BORDER from the start."""

    def __init__(self, geometry: GridGeometry | None = None):
        self.geometry = geometry or GridGeometry()
        self.labels = np.zeros(self.geometry.shape, dtype=np.uint8)
        self._mark_border()
        self.goals_m: list[tuple[float, float]] = []
        self.start_m: tuple[float, float] | None = None

    def _mark_border(self) -> None:
        self.labels[0, :] = self.labels[-1, :] = BORDER
        self.labels[:, 0] = self.labels[:, -1] = BORDER

    def copy(self) -> OccupancyGrid:
        other = OccupancyGrid.__new__(OccupancyGrid)
        other.geometry = self.geometry
        other.labels = self.labels.copy()
        other.goals_m = list(self.goals_m)
        other.start_m = self.start_m
        return other

    def _interior_cell(self, x_m: float, y_m: float, what: str) -> tuple[int, int]:
        row, col = self.geometry.cell_of(x_m, y_m)
        if self.labels[row, col] == BORDER:
            raise GridError(f"{what} ({x_m:.3f}, {y_m:.3f}) m lies on the border or a known "
                            "obstacle")
        return row, col

    def set_goals(self, goals_m) -> None:
        """Replace the goals (at least one) [m]; raises GridError, leaving them unchanged."""
        goals = [(float(x), float(y)) for x, y in goals_m]
        if not goals:
            raise GridError("at least one goal is needed")
        cells = [self._interior_cell(x, y, "goal") for x, y in goals]
        self.labels[self.labels == GOAL] = FREE
        for row, col in cells:
            self.labels[row, col] = GOAL
        self.goals_m = goals
        self._restore_start()

    def set_start(self, x_m: float, y_m: float) -> None:
        """The robot's start [m]: the nearest cell becomes START (not free space)."""
        row, col = self._interior_cell(x_m, y_m, "start")
        if self.labels[row, col] == GOAL:
            raise GridError("the start cannot be a goal cell")
        self.labels[self.labels == START] = FREE
        self.labels[row, col] = START
        self.start_m = (float(x_m), float(y_m))

    def _restore_start(self) -> None:
        if self.start_m is None:
            return
        row, col = self.geometry.cell_of(*self.start_m)
        if self.labels[row, col] == FREE:
            self.labels[row, col] = START

    def clear_sensed(self) -> None:
        self.labels[self.labels == SENSED] = FREE
        self._restore_start()

    def add_known_obstacle(self, mask: np.ndarray) -> None:
        """Obstacles known beforehand (BORDER label) where `mask` is True."""
        self._add(mask, BORDER)

    def add_sensed_obstacle(self, mask: np.ndarray) -> int:
        """Obstacles sensed by a bump where `mask` is True, except goal cells; returns how many
        free cells became obstacles."""
        return self._add(mask, SENSED)

    def _add(self, mask: np.ndarray, label: int) -> int:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != self.labels.shape:
            raise GridError(f"mask shape {mask.shape} is not the grid's {self.labels.shape}")
        target = mask & (self.labels != GOAL) & (self.labels != BORDER)
        if label == SENSED:
            target &= self.labels != START
        added = int(np.count_nonzero(target & (self.labels == FREE)))
        self.labels[target] = label
        return added

    def occupancy_values(self) -> np.ndarray:
        """Cells as nav_msgs/OccupancyGrid values: 0 free (also goal and start), 100 border or
        known obstacle, 70 sensed obstacle; int8, row-major from the origin."""
        values = np.full(self.labels.shape, OCCUPANCY_FREE, dtype=np.int8)
        values[self.labels == BORDER] = OCCUPANCY_KNOWN
        values[self.labels == SENSED] = OCCUPANCY_SENSED
        return values
