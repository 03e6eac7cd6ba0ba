"""Scoring against the true maze (evaluation only)."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial.transform import Rotation

SCORING_RESOLUTION_M = 0.025
BODY_CLEARANCE_M = 0.21  # half the body's width: the centre cannot come closer to a wall


def shortest_path_m(maze, clearance_m: float = BODY_CLEARANCE_M,
                    resolution_m: float = SCORING_RESOLUTION_M) -> float:
    """Shortest path of the robot's centre from start to goal in the true maze [m]: 8-connected
    Dijkstra on a fine grid with the walls dilated by `clearance_m` (a slight overestimate of
    the Euclidean shortest path, at most ~8 %, usually ~3 %)."""
    n = int(round(maze.size_m / resolution_m))
    xs = maze.origin_m[0] + (np.arange(n) + 0.5) * resolution_m
    ys = maze.origin_m[1] + (np.arange(n) + 0.5) * resolution_m
    gx, gy = np.meshgrid(xs, ys)
    blocked = np.zeros((n, n), dtype=bool)
    reach = clearance_m + maze.thickness_m / 2
    for s in maze.segments:
        ax, ay, bx, by = s.x0, s.y0, s.x1, s.y1
        dx, dy = bx - ax, by - ay
        t = np.clip(((gx - ax) * dx + (gy - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        blocked |= np.hypot(gx - (ax + t * dx), gy - (ay + t * dy)) < reach
    free = ~blocked
    ids = -np.ones((n, n), dtype=np.int64)
    ids[free] = np.arange(int(free.sum()))
    rows, cols, weights = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        rs = slice(0, n - dr)
        cs = slice(max(0, -dc), n - max(0, dc))
        a = free[rs, cs]
        b = free[dr:n, max(0, dc):n + min(0, dc)]
        r0, c0 = np.nonzero(a & b)
        c0 = c0 + max(0, -dc)
        rows.append(ids[r0, c0])
        cols.append(ids[r0 + dr, c0 + dc])
        weights.append(np.full(r0.size, math.hypot(dr, dc) * resolution_m))
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(int(free.sum()),) * 2).tocsr()

    def cell(p):
        c = int((p[0] - maze.origin_m[0]) / resolution_m)
        r = int((p[1] - maze.origin_m[1]) / resolution_m)
        return ids[r, c]

    start, goal = cell(maze.start_m), cell(maze.goal_m)
    if start < 0 or goal < 0:
        raise ValueError("start or goal inside a dilated wall")
    distance = dijkstra(graph, directed=False, indices=start)[goal]
    return float(distance)


def contact_wall_distance_m(maze, point_base_m, base_position_m, base_orientation_xyzw) -> float:
    """How far a sensed contact point lies from the true walls [m] (0 on a wall surface):
    `point_base_m` in base_link, placed in the world by the true base pose (position [m],
    orientation quaternion x, y, z, w). A contact sensed where there is no wall is a false
    bump; one a few cm off is the estimate's error."""
    from ubot5_sim.maze_generator import distance_to_walls_m

    quaternion = np.asarray(base_orientation_xyzw, dtype=float)
    if not (np.isfinite(quaternion).all() and np.linalg.norm(quaternion) > 0):
        raise ValueError("base orientation: not a quaternion")
    world_from_base = Rotation.from_quat(quaternion)  # normalises it
    point = np.asarray(base_position_m, dtype=float) + world_from_base.apply(
        np.asarray(point_base_m, dtype=float))
    if not np.isfinite(point).all():
        raise ValueError("contact point or base position: not finite")
    return max(0.0, distance_to_walls_m(maze, float(point[0]), float(point[1])))


def label_count(mask) -> int:
    return int(ndimage.label(mask)[1])


def horizontal_normal_error_deg(normal_base, rotation_world_from_base, true_normal_world
                                ) -> float:
    """Angle [deg] between an estimated contact normal (base frame) and the true one (world),
    both projected on the floor plane; nan when either is vertical."""
    a = (np.asarray(rotation_world_from_base, dtype=float) @ np.asarray(normal_base, float))[:2]
    b = np.asarray(true_normal_world, dtype=float)[:2]
    if np.linalg.norm(a) < 1e-9 or np.linalg.norm(b) < 1e-9:
        return math.nan
    return math.degrees(abs(math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b))))
