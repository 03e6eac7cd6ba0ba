"""Seeded random mazes (walls as segments) for the maze-crossing experiment.

A perfect maze (recursive backtracker) on a `cells` x `cells` lattice over a square of
`size_m`, so every two lattice cells are joined by exactly one corridor path; optional
extra openings (`loops`) make it braided. The corridors' clear width is the lattice pitch
minus the wall thickness and must be at least `min_corridor_m` (0.8 m by default). The maze
is placed so that the start cell's centre is at the world origin, where the simulated robot
stands; the goal is a random cell whose corridor distance from the start lies in
[`min_goal_cells`, `max_goal_cells`] lattice cells (or the farthest cells if none does).

Segments are `pybullet_world.WallSegment`s, for `Ubot5Simulator.spawn_walls` or a maze file
(`to_maze_file_text`, read by `maze_file.load_maze_segments`). Walls must be taller than the
end-effectors (about 0.46 m above the floor in the bumper posture): `height_m` 0.6 m.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
import yaml

from ubot5_sim.pybullet_world import WallSegment


class MazeError(ValueError):
    """Maze settings that cannot give corridors of the required width."""


@dataclass(frozen=True)
class Maze:
    """A generated maze in the world frame [m]."""

    seed: int
    cells: int
    pitch_m: float
    origin_m: tuple[float, float]  # lower-left corner of the maze square
    segments: tuple[WallSegment, ...]
    start_m: tuple[float, float]
    goal_m: tuple[float, float]
    start_cell: tuple[int, int]
    goal_cell: tuple[int, int]
    corridor_cells: int  # corridor distance start -> goal, in lattice cells
    thickness_m: float
    height_m: float

    @property
    def size_m(self) -> float:
        return self.cells * self.pitch_m

    @property
    def corridor_width_m(self) -> float:
        return self.pitch_m - self.thickness_m

    def to_maze_file_text(self) -> str:
        data = {"walls": [[round(v, 6) for v in (s.x0, s.y0, s.x1, s.y1)]
                          for s in self.segments],
                "thickness_m": self.thickness_m, "height_m": self.height_m,
                "start": [round(v, 6) for v in self.start_m],
                "goal": [round(v, 6) for v in self.goal_m], "seed": self.seed}
        return f"# Random maze, seed {self.seed} (ubot5_sim.maze_generator)\n" + yaml.safe_dump(
            data, default_flow_style=None, sort_keys=False)


def generate_maze(seed: int, size_m: float = 5.0, cells: int = 5, thickness_m: float = 0.05,
                  height_m: float = 0.6, min_corridor_m: float = 0.8, loops: int = 1,
                  min_goal_cells: int = 3, max_goal_cells: int = 6) -> Maze:
    """A random maze; raises MazeError when the corridors would be narrower than allowed."""
    if cells < 2 or size_m <= 0 or thickness_m <= 0 or height_m <= 0:
        raise MazeError("need >= 2 cells and positive size, thickness and height")
    pitch = size_m / cells
    if pitch - thickness_m < min_corridor_m - 1e-9:
        raise MazeError(f"{cells} cells over {size_m} m leave {pitch - thickness_m:.2f} m "
                        f"corridors (< {min_corridor_m} m)")
    rng = np.random.default_rng(seed)
    # open[(r, c, dir)]: passage from cell (r, c) east (0) or north (1)
    east = np.zeros((cells, cells), dtype=bool)
    north = np.zeros((cells, cells), dtype=bool)
    visited = np.zeros((cells, cells), dtype=bool)
    stack = [(int(rng.integers(cells)), int(rng.integers(cells)))]
    visited[stack[0]] = True
    while stack:
        r, c = stack[-1]
        options = [(r + dr, c + dc) for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
                   if 0 <= r + dr < cells and 0 <= c + dc < cells and not visited[r + dr, c + dc]]
        if not options:
            stack.pop()
            continue
        nr, nc = options[int(rng.integers(len(options)))]
        _open(east, north, (r, c), (nr, nc))
        visited[nr, nc] = True
        stack.append((nr, nc))
    for _ in range(loops):
        walls = [(r, c, 0) for r in range(cells) for c in range(cells - 1) if not east[r, c]]
        walls += [(r, c, 1) for r in range(cells - 1) for c in range(cells) if not north[r, c]]
        if walls:
            r, c, d = walls[int(rng.integers(len(walls)))]
            (east if d == 0 else north)[r, c] = True
    start = (int(rng.integers(cells)), int(rng.integers(cells)))
    distance = _corridor_distances(east, north, start)
    far = np.argwhere((distance >= min_goal_cells) & (distance <= max_goal_cells))
    if len(far) == 0:
        far = np.argwhere(distance == distance.max())
    goal = tuple(int(v) for v in far[int(rng.integers(len(far)))])
    origin = (-(start[1] + 0.5) * pitch, -(start[0] + 0.5) * pitch)
    segments = _segments(east, north, pitch, origin)
    centre = lambda cell: (origin[0] + (cell[1] + 0.5) * pitch,  # noqa: E731
                           origin[1] + (cell[0] + 0.5) * pitch)
    return Maze(seed, cells, pitch, origin, tuple(segments), centre(start), centre(goal),
                start, goal, int(distance[goal]), thickness_m, height_m)


def _open(east, north, a, b) -> None:
    (r, c), (nr, nc) = a, b
    if nr == r:
        east[r, min(c, nc)] = True
    else:
        north[min(r, nr), c] = True


def _corridor_distances(east, north, start) -> np.ndarray:
    cells = east.shape[0]
    distance = np.full((cells, cells), -1)
    distance[start] = 0
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        moves = []
        if c + 1 < cells and east[r, c]:
            moves.append((r, c + 1))
        if c > 0 and east[r, c - 1]:
            moves.append((r, c - 1))
        if r + 1 < cells and north[r, c]:
            moves.append((r + 1, c))
        if r > 0 and north[r - 1, c]:
            moves.append((r - 1, c))
        for cell in moves:
            if distance[cell] < 0:
                distance[cell] = distance[r, c] + 1
                queue.append(cell)
    return distance


def _segments(east, north, pitch, origin) -> list[WallSegment]:
    """Walls as maximal straight segments (outer walls included)."""
    cells = east.shape[0]
    ox, oy = origin
    segments = []
    # vertical wall lines x = k pitch: wall between (r, k-1) and (r, k) unless open
    for k in range(cells + 1):
        closed = [k in (0, cells) or not east[r, k - 1] for r in range(cells)]
        segments += [WallSegment(ox + k * pitch, oy + a * pitch, ox + k * pitch, oy + b * pitch)
                     for a, b in _runs(closed)]
    for k in range(cells + 1):
        closed = [k in (0, cells) or not north[k - 1, c] for c in range(cells)]
        segments += [WallSegment(ox + a * pitch, oy + k * pitch, ox + b * pitch, oy + k * pitch)
                     for a, b in _runs(closed)]
    return segments


def _runs(flags) -> list[tuple[int, int]]:
    runs, start = [], None
    for i, flag in enumerate(list(flags) + [False]):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            runs.append((start, i))
            start = None
    return runs


def distance_to_walls_m(maze: Maze, x_m: float, y_m: float) -> float:
    """Distance from a point to the nearest wall surface [m] (walls of `thickness_m`)."""
    best = math.inf
    p = np.array([x_m, y_m])
    for s in maze.segments:
        a, b = np.array([s.x0, s.y0]), np.array([s.x1, s.y1])
        t = float(np.clip(np.dot(p - a, b - a) / max(np.dot(b - a, b - a), 1e-12), 0, 1))
        best = min(best, float(np.linalg.norm(p - (a + t * (b - a)))))
    return best - maze.thickness_m / 2
