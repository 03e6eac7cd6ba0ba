"""Labelled grids for tests and the planner benchmark: open rooms, serpentine mazes and random
obstacle fields (labels as in occupancy_grid)."""
from __future__ import annotations

import numpy as np

from ubot5_planner.occupancy_grid import BORDER, GOAL


def bordered(n: int, m: int | None = None) -> np.ndarray:
    labels = np.zeros((n, m or n), dtype=np.uint8)
    labels[0, :] = labels[-1, :] = labels[:, 0] = labels[:, -1] = BORDER
    return labels


def serpentine(n: int, corridor: int, wall: int = 1) -> np.ndarray:
    """Horizontal corridors `corridor` cells wide joined at alternate ends; goal in the
    first corridor's corner, so the last corridor is the farthest."""
    labels = bordered(n)
    row, k = 1 + corridor, 0
    while row < n - 2:
        labels[row:row + wall, :] = BORDER
        if k % 2 == 0:
            labels[row:row + wall, n - 1 - corridor:n - 1] = 0
        else:
            labels[row:row + wall, 1:1 + corridor] = 0
        row += wall + corridor
        k += 1
    labels[1, 1] = GOAL
    return labels


def random_field(n: int, seed: int, density: float = 0.25) -> np.ndarray:
    rng = np.random.default_rng(seed)
    labels = bordered(n)
    blocks = rng.random((n, n)) < density
    blocks[0, :] = blocks[-1, :] = blocks[:, 0] = blocks[:, -1] = False
    labels[blocks] = BORDER
    free = np.argwhere(labels == 0)
    for row, col in free[rng.choice(len(free), size=2, replace=False)]:
        labels[row, col] = GOAL
    return labels
