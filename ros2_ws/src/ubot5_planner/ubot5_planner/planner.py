"""The harmonic-function planner, ROS-free: grid, goals and start, bumps in, potential and
streamline out. The planner node and the in-process maze experiment both drive this class.

A bump's ellipse stands for more than was felt: the footprint around the contact point, and
a wall patch `patch_half_length_m` either side of it. Where the patch is wrong, at a wall
end beside an opening, the ellipses can close a real way through. So when the grid leaves
no path, the planner puts every bump in again with the shorter `no_path_patch_half_length_m`
patch and plans once more; the footprint dilation stays. Only when that frees no cell does
"no path" stand.

A bump inside the bumps already in the grid (its ellipse adds under `REPEAT_NEW_FRACTION` of
its cells) says the robot met a wall the grid had: the footprint dilation left the
streamline too close to it there (the end-effectors reach past the footprint), and the same
plan would meet it again. With `repeat_growth_m` > 0 such a bump goes in with its footprint
radius grown by that much over the largest growth of the bumps within a footprint radius of
it, up to `repeat_growth_max_m`; the no-path second try puts it in again ungrown."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ubot5_planner.bump_obstacles import (
    BumpError,
    EllipseSizing,
    contact_in_grid_frame,
    ellipse_mask,
)
from ubot5_planner.harmonic_solver import FactorCache, LogPotential, solve_log_potential
from ubot5_planner.occupancy_grid import FREE, SENSED, GridError, GridGeometry, OccupancyGrid
from ubot5_planner.potential_field import NoPathError, PotentialField

REPEAT_NEW_FRACTION = 0.1  # a bump whose ellipse adds fewer of its cells is a repeat


class Bump(NamedTuple):
    """A contact as inserted: point (x, y) [m] and planar normal in the grid frame, and the
    footprint radius its repeat growth added [m]."""

    point_m: tuple[float, float]
    normal: tuple[float, float]
    growth_m: float = 0.0


@dataclass
class Plan:
    """A streamline from the robot (N x 2 [m], empty when there is no path)."""

    path_m: np.ndarray
    no_path: bool
    solve_s: float
    message: str = ""


class HarmonicPlanner:
    def __init__(self, geometry: GridGeometry | None = None,
                 sizing: EllipseSizing | None = None,
                 no_path_patch_half_length_m: float | None = 0.0,
                 repeat_growth_m: float = 0.0, repeat_growth_max_m: float = 0.16):
        """`no_path_patch_half_length_m` [m]: the patch of the bumps put in again when the
        grid leaves no path (None: no second try); at most the sizing's patch.
        `repeat_growth_m` [m] (0: off) and its cap `repeat_growth_max_m` [m]: the footprint
        radius a repeated bump adds (module docstring)."""
        if not (0 <= repeat_growth_m <= repeat_growth_max_m and math.isfinite(repeat_growth_max_m)):
            raise BumpError(f"repeat growth {repeat_growth_m} m must be >= 0 and at most its "
                            f"cap {repeat_growth_max_m} m (finite)")
        self.repeat_growth_m = float(repeat_growth_m)
        self.repeat_growth_max_m = float(repeat_growth_max_m)
        self.bump_growths = 0  # repeated bumps put in grown
        self.sizing = sizing or EllipseSizing()
        self.no_path_sizing: EllipseSizing | None = None
        if no_path_patch_half_length_m is not None:
            if not no_path_patch_half_length_m <= self.sizing.patch_half_length_m:
                raise BumpError(
                    f"no-path patch half-length {no_path_patch_half_length_m} m must be at most "
                    f"the bumps' {self.sizing.patch_half_length_m} m")
            self.no_path_sizing = EllipseSizing(self.sizing.footprint_radius_m,
                                                no_path_patch_half_length_m)
        self.bump_shrinks = 0  # times the bumps were put in again for a no path
        self.grid = OccupancyGrid(geometry or GridGeometry())
        self._field: PotentialField | None = None
        self._factors = FactorCache()  # re-solves after a bump re-factor only what changed
        self.last_solve_s = 0.0
        self.bumps: list[Bump] = []

    @property
    def geometry(self) -> GridGeometry:
        return self.grid.geometry

    def configure(self, geometry: GridGeometry) -> list[str]:
        """New grid size/resolution: sensed obstacles cleared, start and goals kept where they
        still fit; returns what was dropped."""
        old = self.grid
        self.grid = OccupancyGrid(geometry)
        self.bumps.clear()
        self._field = None
        self._factors.clear()
        dropped = []
        if old.goals_m:
            kept = [g for g in old.goals_m if self._fits(g)]
            dropped += [f"goal {g}" for g in old.goals_m if g not in kept]
            if kept:
                self.grid.set_goals(kept)
        if old.start_m is not None:
            if self._fits(old.start_m):
                self.grid.set_start(*old.start_m)
            else:
                dropped.append(f"start {old.start_m}")
        return dropped

    def _fits(self, point) -> bool:
        try:
            self.grid.copy().set_goals([point])
        except GridError:
            return False
        return True

    def set_start(self, x_m: float, y_m: float) -> None:
        self.grid.set_start(x_m, y_m)
        self._field = None

    def set_goals(self, goals_m) -> None:
        self.grid.set_goals(goals_m)
        self._field = None

    def reset(self) -> None:
        """Forget sensed obstacles (start and goals stay)."""
        self.grid.clear_sensed()
        self.bumps.clear()
        self._field = None

    def insert_obstacle(self, point_m, normal) -> int:
        """An ellipse at a contact (grid frame), grown when it repeats a bump (module
        docstring); returns the number of free cells it took."""
        mask = ellipse_mask(self.geometry, point_m, normal, self.sizing)
        growth_m = self._repeat_growth_m(point_m, mask)
        if growth_m > 0:
            mask = ellipse_mask(self.geometry, point_m, normal, EllipseSizing(
                self.sizing.footprint_radius_m + growth_m, self.sizing.patch_half_length_m))
            self.bump_growths += 1
        added = self.grid.add_sensed_obstacle(mask)
        self.bumps.append(Bump((float(point_m[0]), float(point_m[1])),
                               (float(normal[0]), float(normal[1])), growth_m))
        self._field = None
        return added

    def _repeat_growth_m(self, point_m, mask: np.ndarray) -> float:
        """The footprint radius [m] a bump with this ellipse adds: 0 unless it repeats."""
        if self.repeat_growth_m <= 0:
            return 0.0
        cells = np.count_nonzero(mask)
        if cells == 0 or (np.count_nonzero(mask & (self.grid.labels == FREE))
                          >= REPEAT_NEW_FRACTION * cells):
            return 0.0
        near = [b.growth_m for b in self.bumps
                if math.hypot(b.point_m[0] - point_m[0], b.point_m[1] - point_m[1])
                <= self.sizing.footprint_radius_m]
        return min(max(near, default=0.0) + self.repeat_growth_m, self.repeat_growth_max_m)

    def insert_contact(self, contact_point_base_m, contact_normal_base, robot_pose) -> int:
        """A contact in the base frame at robot pose (x [m], y [m], yaw [rad]) in the grid."""
        point, normal = contact_in_grid_frame(contact_point_base_m, contact_normal_base,
                                              *robot_pose)
        return self.insert_obstacle(point, normal)

    def field(self) -> PotentialField:
        """The potential for the current grid (solved once per change)."""
        if self._field is None:
            if not self.grid.goals_m:
                raise GridError("no goal set")
            start = time.perf_counter()
            potential: LogPotential = solve_log_potential(self.grid.labels,
                                                            self._factors)
            self.last_solve_s = time.perf_counter() - start
            self._field = PotentialField(self.geometry, potential, self.grid.labels)
        return self._field

    def plan(self, x_m: float, y_m: float) -> Plan:
        """Streamline from (x, y) [m] in the grid frame to a goal; with no path, a second
        try with the bumps' patches shortened (module docstring)."""
        plan = self._streamline(x_m, y_m)
        if plan.no_path:
            freed = self._shrink_bumps()
            if freed:
                retry = self._streamline(x_m, y_m)
                note = (f"no path with the bumps' {self.sizing.patch_half_length_m} m patches "
                        f"({plan.message}); {len(self.bumps)} bumps put in again with "
                        f"{self.no_path_sizing.patch_half_length_m} m patches freed {freed} "
                        "cells")
                retry.message = (f"{note}, still no path: {retry.message}" if retry.no_path
                                 else note)
                return retry
        return plan

    def _streamline(self, x_m: float, y_m: float) -> Plan:
        field = self.field()
        try:
            path = field.streamline(x_m, y_m)
        except NoPathError as exc:
            return Plan(np.zeros((0, 2)), True, self.last_solve_s, str(exc))
        return Plan(path, False, self.last_solve_s)

    def _shrink_bumps(self) -> int:
        """Every bump again at `no_path_sizing`; returns how many cells that freed."""
        if self.no_path_sizing is None or not self.bumps:
            return 0
        sensed_before = np.count_nonzero(self.grid.labels == SENSED)
        self.grid.clear_sensed()
        for point, normal, _ in self.bumps:
            self.grid.add_sensed_obstacle(
                ellipse_mask(self.geometry, point, normal, self.no_path_sizing))
        freed = int(sensed_before - np.count_nonzero(self.grid.labels == SENSED))
        if freed:
            self._field = None
            self.bump_shrinks += 1
        return freed
