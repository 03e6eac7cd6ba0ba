"""Directions from a published streamline (the navigator node's guide, see navigator).

The planner node publishes the streamline from the robot's pose (nav_msgs/Path) whenever it
re-plans and at its path rate; this guide heads for the point `lookahead_m` further along the
path than the path point nearest the robot. After a bump the planner node inserts the
contacts itself; `replan` waits for a path stamped after the request.
"""

from __future__ import annotations

import math

import numpy as np

from ubot5_planner.potential_field import NoPathError


class PathGuide:
    def __init__(self, lookahead_m: float = 0.2, goal_tolerance_m: float = 0.15,
                 max_path_age_s: float = 3.0):
        if not (lookahead_m > 0 and goal_tolerance_m > 0 and max_path_age_s > 0):
            raise ValueError("lookahead, goal tolerance and path age must be > 0")
        self.lookahead_m = lookahead_m
        self.goal_tolerance_m = goal_tolerance_m
        self.max_path_age_s = max_path_age_s
        self.path_m = np.zeros((0, 2))
        self.path_stamp_s = -math.inf
        self.goals_m: list[tuple[float, float]] = []
        self._requested_s: float | None = None
        self.last_message = ""

    def set_path(self, points_m, stamp_s: float) -> None:
        points = np.asarray(points_m, dtype=float).reshape(-1, 2)
        if not np.isfinite(points).all():
            raise ValueError("path points must be finite")
        self.path_m = points
        self.path_stamp_s = float(stamp_s)

    def set_goals(self, goals_m) -> None:
        self.goals_m = [(float(x), float(y)) for x, y in goals_m]

    def heading(self, x_m: float, y_m: float) -> float:
        path = self.path_m
        if len(path) == 0:
            raise NoPathError("the planner has no path")
        if len(path) == 1:
            target = path[0]
        else:
            distances = np.hypot(path[:, 0] - x_m, path[:, 1] - y_m)
            nearest = int(np.argmin(distances))
            steps = np.hypot(*np.diff(path[nearest:], axis=0).T)
            along = np.concatenate([[0.0], np.cumsum(steps)])
            ahead = int(np.searchsorted(along, self.lookahead_m))
            target = path[min(nearest + ahead, len(path) - 1)]
        dx, dy = target[0] - x_m, target[1] - y_m
        if math.hypot(dx, dy) < 1e-6:
            dx, dy = path[-1][0] - x_m, path[-1][1] - y_m
            if math.hypot(dx, dy) < 1e-6:
                raise NoPathError("at the end of the path")
        return math.atan2(dy, dx)

    def insert(self, contacts) -> int:
        return 0  # the planner node inserts contacts from contact_events itself

    def replan(self, now_s: float, pose) -> bool | None:
        if self._requested_s is None:
            self._requested_s = now_s
        if self.path_stamp_s < self._requested_s:
            if now_s - self._requested_s > self.max_path_age_s:
                self._requested_s = None
                self.last_message = "no new path from the planner"
                return False
            return None
        self._requested_s = None
        if len(self.path_m) == 0:
            self.last_message = "the planner found no path"
            return False
        return True

    def at_goal(self, x_m: float, y_m: float) -> bool:
        tol = self.goal_tolerance_m
        return any(math.hypot(x_m - gx, y_m - gy) <= tol for gx, gy in self.goals_m)
