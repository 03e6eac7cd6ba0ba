"""Which straight approaches to a wall end the bumper spheres feel before the body does.

A plan-view count for the maze (thesis 5.2): the robot drives straight ahead (+x, base
frame) toward one wall of `wall_thickness_m`, a segment from its end E at a random lateral
offset in +-`lateral_range_m` and a random direction. Each trial slides the wall toward the
robot in `step_m` steps and records the first step at which it comes within reach of a body
shape (the collision shapes of the links other than the arms, as seen from above: boxes and
horizontal cylinders by their bounding rectangles, spheres and upright cylinders as discs)
and of an end-effector sphere. The body is first when it is reached strictly earlier;
trials reached by neither, or touching at the start, are not encounters.

Straight approaches only: a turning robot sweeps its spheres sideways, which this does not
count. `rank_mirrored_placements` ranks a grid of mirrored sphere pairs by that count; it
does not ask whether the arms reach them, so its answer bounds what any posture can do.
ROS-free; lengths [m], angles [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubot5_force.arm_kinematics import BodyShape, half_extents

ANGLE_BIN_RAD = math.radians(15.0)


class CoverageError(ValueError):
    """Bad coverage settings or shapes."""


@dataclass(frozen=True)
class PlanFootprint:
    """The body from above, base frame [m]: rectangles (x_min, x_max, y_min, y_max) and
    discs (x, y, radius)."""

    rectangles: np.ndarray  # (R, 4)
    discs: np.ndarray  # (D, 3)


def plan_footprint(shapes: list[BodyShape], ground_z_m: float, wall_height_m: float
                   ) -> PlanFootprint:
    """The shapes a wall standing from `ground_z_m` (base frame) up `wall_height_m` can meet,
    seen from above."""
    if not wall_height_m > 0:
        raise CoverageError("wall_height_m must be > 0")
    rectangles, discs = [], []
    for shape in shapes:
        if shape.kind not in ("box", "cylinder", "sphere"):
            raise CoverageError(f"{shape.link}: unknown shape kind {shape.kind!r}")
        half = half_extents(shape)
        centre = np.asarray(shape.centre, dtype=float)
        if centre[2] + half[2] < ground_z_m or centre[2] - half[2] > ground_z_m + wall_height_m:
            continue
        upright_cylinder = shape.kind == "cylinder" and abs(shape.rotation[2, 2]) > 1 - 1e-9
        if shape.kind == "sphere" or upright_cylinder:
            discs.append((centre[0], centre[1], float(shape.size[0])))
        else:
            rectangles.append((centre[0] - half[0], centre[0] + half[0],
                               centre[1] - half[1], centre[1] + half[1]))
    return PlanFootprint(np.asarray(rectangles, dtype=float).reshape(-1, 4),
                         np.asarray(discs, dtype=float).reshape(-1, 3))


@dataclass(frozen=True)
class CoverageResult:
    """Encounters and how many of them reached the body first; per bin of the angle between
    the wall's direction from its end and the heading (`ANGLE_BIN_RAD` wide, 0 to pi)."""

    encounters: int
    body_first: int
    encounters_by_angle: tuple
    body_first_by_angle: tuple

    @property
    def body_first_fraction(self) -> float:
        return self.body_first / self.encounters if self.encounters else math.nan


def _point_segment_distance(points, a, b):
    """Distances (N, M) from points (M, 2) to segments a -> b (N, 2)."""
    ab = b - a
    length2 = np.maximum((ab**2).sum(1), 1e-18)[:, None]
    rel = points[None, :, :] - a[:, None, :]
    t = np.clip((rel * ab[:, None, :]).sum(2) / length2, 0.0, 1.0)
    closest = a[:, None, :] + t[..., None] * ab[:, None, :]
    return np.linalg.norm(points[None, :, :] - closest, axis=2)


def _segment_hits_rectangle(a, b, rect):
    """(N, M) whether the segments a -> b, (N, M, 2) each, cross the rectangle (clipping
    the segment's parameter to each slab, Liang-Barsky)."""
    direction = b - a
    t_low = np.zeros(a.shape[:2])
    t_high = np.ones(a.shape[:2])
    for axis, (lo, hi) in enumerate(((rect[0], rect[1]), (rect[2], rect[3]))):
        d = direction[..., axis]
        p = a[..., axis]
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (lo - p) / d
            t2 = (hi - p) / d
        parallel = np.abs(d) < 1e-12
        inside = (p >= lo) & (p <= hi)
        t_low = np.where(parallel, np.where(inside, t_low, np.inf),
                         np.maximum(t_low, np.minimum(t1, t2)))
        t_high = np.where(parallel, np.where(inside, t_high, -np.inf),
                          np.minimum(t_high, np.maximum(t1, t2)))
    return t_low <= t_high


def _rectangle_distance(a, b, rect, shifts):
    """Distances (N, M) from the rectangle to the segments a -> b (N, 2) moved by -shifts
    (M,) along x."""
    shift = np.stack([shifts, np.zeros_like(shifts)], axis=1)  # (M, 2)
    a_s = a[:, None, :] - shift[None]
    b_s = b[:, None, :] - shift[None]
    lo = np.array([rect[0], rect[2]])
    hi = np.array([rect[1], rect[3]])
    end_a = np.linalg.norm(a_s - np.clip(a_s, lo, hi), axis=2)
    end_b = np.linalg.norm(b_s - np.clip(b_s, lo, hi), axis=2)
    best = np.minimum(end_a, end_b)
    for corner in ((rect[0], rect[2]), (rect[0], rect[3]), (rect[1], rect[2]),
                   (rect[1], rect[3])):
        points = np.asarray(corner)[None, :] + shift  # the corner moved instead of the wall
        best = np.minimum(best, _point_segment_distance(points, a, b))
    return np.where(_segment_hits_rectangle(a_s, b_s, rect), 0.0, best)


def _first_reach(distances, reach, never: int):
    """Index of the first step (axis 1) with distance <= reach, else `never`."""
    hit = distances <= reach
    return np.where(hit.any(1), hit.argmax(1), never)


def _first_disc_reach(a, b, shifts, x, y, reach, never: int):
    """First step at which the segments a -> b, moved by -shifts along x, come within
    `reach` of the point (x, y), else `never`."""
    points = np.stack([x + shifts, np.full_like(shifts, y)], axis=1)  # the point moved instead
    return _first_reach(_point_segment_distance(points, a, b), reach, never)


def wall_end_coverage(footprint: PlanFootprint, sphere_centres_xy, sphere_radius_m: float,
                      wall_thickness_m: float = 0.05, trials: int = 2000, seed: int = 0,
                      lateral_range_m: float = 0.3, start_ahead_m: float = 0.6,
                      wall_length_m: float = 1.5, step_m: float = 0.002) -> CoverageResult:
    """Count straight approaches to a wall end met by the body before any sphere (module
    docstring). `sphere_centres_xy`: (K, 2) base frame [m], K >= 0."""
    spheres = np.asarray(sphere_centres_xy, dtype=float).reshape(-1, 2)
    if not (sphere_radius_m > 0 and wall_thickness_m > 0 and step_m > 0 and trials >= 1
            and lateral_range_m > 0 and wall_length_m > 0):
        raise CoverageError("radius, thickness, step, ranges and trials must be > 0")
    if not np.isfinite(spheres).all():
        raise CoverageError("sphere centres must be finite")
    front = max([float(r[1]) for r in footprint.rectangles]
                + [float(d[0] + d[2]) for d in footprint.discs] + [-math.inf])
    if not start_ahead_m > front + wall_thickness_m:
        raise CoverageError(f"start_ahead_m must be ahead of the body's front ({front:.3f} m)")
    rng = np.random.default_rng(seed)
    lateral = rng.uniform(-lateral_range_m, lateral_range_m, trials)
    direction = rng.uniform(-math.pi, math.pi, trials)
    a = np.stack([np.full(trials, start_ahead_m), lateral], axis=1)
    b = a + wall_length_m * np.stack([np.cos(direction), np.sin(direction)], axis=1)
    shifts = np.arange(0.0, start_ahead_m + wall_length_m, step_m)
    half = wall_thickness_m / 2
    never = len(shifts)
    body = np.full(trials, never)
    for rect in footprint.rectangles:
        body = np.minimum(body, _first_reach(_rectangle_distance(a, b, rect, shifts), half,
                                             never))
    for x, y, radius in footprint.discs:
        body = np.minimum(body, _first_disc_reach(a, b, shifts, x, y, radius + half, never))
    sphere = np.full(trials, never)
    for x, y in spheres:
        sphere = np.minimum(sphere, _first_disc_reach(a, b, shifts, x, y,
                                                      sphere_radius_m + half, never))
    met = np.minimum(body, sphere)
    encounter = (met < never) & (met > 0)
    body_first = encounter & (body < sphere)
    angle = np.abs(direction)
    bins = np.minimum((angle // ANGLE_BIN_RAD).astype(int), int(math.pi / ANGLE_BIN_RAD) - 1)
    n_bins = int(round(math.pi / ANGLE_BIN_RAD))
    return CoverageResult(
        encounters=int(encounter.sum()), body_first=int(body_first.sum()),
        encounters_by_angle=tuple(int(v) for v in np.bincount(bins[encounter],
                                                              minlength=n_bins)),
        body_first_by_angle=tuple(int(v) for v in np.bincount(bins[body_first],
                                                              minlength=n_bins)))


@dataclass(frozen=True)
class Placement:
    """A mirrored sphere pair (x, +-abs_y) [m] and the fraction of its encounters that
    reached the body first."""

    x_m: float
    abs_y_m: float
    body_first_fraction: float


def rank_mirrored_placements(footprint: PlanFootprint, xs_m, abs_ys_m,
                             sphere_radius_m: float, wall_thickness_m: float = 0.05,
                             **coverage) -> list[Placement]:
    """Every pair (x, +-|y|) of the grid `xs_m` x `abs_ys_m`, fewest body-first approaches
    first (grid order on a tie). `coverage`: `wall_end_coverage`'s trials, seed, ranges and
    step, the same walls for every pair."""
    xs = [float(v) for v in xs_m]
    ys = [float(v) for v in abs_ys_m]
    if not xs or not ys or not all(math.isfinite(v) for v in xs + ys) or min(ys) < 0:
        raise CoverageError("the grid needs finite x values and finite |y| values >= 0")
    placements = [
        Placement(x, y, wall_end_coverage(footprint, [(x, y), (x, -y)], sphere_radius_m,
                                          wall_thickness_m, **coverage).body_first_fraction)
        for x in xs for y in ys]
    return sorted(placements, key=lambda p: p.body_first_fraction)
