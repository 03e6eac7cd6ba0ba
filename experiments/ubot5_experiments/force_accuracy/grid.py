"""The 29 grid locations of Figure 3.1 and an arm posture for each.

A regular Cartesian grid in front of the robot and below the right shoulder (base frame,
REP 103). Postures come from damped least-squares inverse kinematics with a preference for
the proximal links heading downward and outward, as the thesis picked them by hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ubot5_force.arm_kinematics import ArmGeometry, fk_and_jacobian, within_limits

GRID_SPACING_M = 0.04
LOCATION_COUNT = 29
# Joint-space preference (tilt, pan, twist, elbow) [rad] and its weight in the IK null space.
PREFERRED_POSTURE_RAD = np.array([0.3, 0.25, 0.0, 0.2])


@dataclass(frozen=True)
class GridLocation:
    label: int  # 1..29, as in Figure 3.2
    position_base_m: np.ndarray
    posture_rad: np.ndarray  # tilt, pan, twist, elbow


def solve_ik(geom: ArmGeometry, target_m: np.ndarray, seeds: np.ndarray, iterations: int = 200,
             damping: float = 1e-3, posture_gain: float = 0.05) -> np.ndarray | None:
    """A within-limits posture reaching `target_m` to 0.1 mm, closest to the preference.

    Runs damped least squares from all `seeds` (k x 4) at once, with a null-space pull towards
    PREFERRED_POSTURE_RAD; None if no seed converges.
    """
    q = np.array(seeds, dtype=float)
    for _ in range(iterations):
        p, jac = fk_and_jacobian(geom, q)
        err = target_m - p
        jjt = jac @ np.swapaxes(jac, -1, -2) + damping * np.eye(3)
        pinv = np.swapaxes(jac, -1, -2) @ np.linalg.inv(jjt)
        step = (pinv @ err[..., None])[..., 0]
        null = np.eye(4) - pinv @ jac
        step += posture_gain * (null @ (PREFERRED_POSTURE_RAD - q)[..., None])[..., 0]
        q = np.clip(q + step, geom.lower, geom.upper)
    p = fk_and_jacobian(geom, q)[0]
    ok = (np.linalg.norm(p - target_m, axis=-1) < 1e-4) & within_limits(geom, q)
    # Keep away from the elbow's straight singularity and from joint limits.
    margin = np.min(np.minimum(q - geom.lower, geom.upper - q), axis=-1)
    ok &= margin > 0.05
    if not ok.any():
        return None
    cost = np.linalg.norm(q - PREFERRED_POSTURE_RAD, axis=-1)
    cost[~ok] = np.inf
    return q[int(np.argmin(cost))]


def grid_locations(geom: ArmGeometry, count: int = LOCATION_COUNT,
                   spacing_m: float = GRID_SPACING_M, min_height_above_ground_m: float = 0.12,
                   seed: int = 0, offset_m=(0.0, 0.0, 0.0)) -> list[GridLocation]:
    """`count` reachable grid points in front of the body and below the shoulder, nearest first.

    Points are ordered by distance from a centre 0.25 m in front of and 0.17 m below the
    shoulder, so the grid is compact; each gets the IK posture of `solve_ik`.
    """
    shoulder = geom.shoulder
    centre = shoulder + np.array([0.22, geom.sign * 0.03, -0.15]) + np.asarray(offset_m)
    steps = np.arange(-3, 4) * spacing_m
    candidates = (centre + np.stack(np.meshgrid(steps, steps, steps, indexing="ij"),
                                    axis=-1).reshape(-1, 3))
    rel = candidates - shoulder
    distance = np.linalg.norm(rel, axis=1)
    keep = ((rel[:, 2] < -0.03) & (candidates[:, 0] > geom.body_front_x + 0.05)
            & (candidates[:, 2] > geom.ground_z + min_height_above_ground_m)
            & (distance < 0.95 * geom.reach) & (distance > 0.45 * geom.reach))
    candidates = candidates[keep]
    order = np.argsort(np.linalg.norm(candidates - centre, axis=1), kind="stable")
    rng = np.random.default_rng(seed)
    seeds = np.column_stack([rng.uniform(geom.lower[i], geom.upper[i], 64) for i in range(4)])
    seeds = np.vstack([PREFERRED_POSTURE_RAD, seeds])
    locations: list[GridLocation] = []
    for index in order:
        posture = solve_ik(geom, candidates[index], seeds)
        if posture is None:
            continue
        locations.append(GridLocation(len(locations) + 1, candidates[index], posture))
        if len(locations) == count:
            break
    # Number the chosen points in grid order (x, then y, then z) as Figure 3.2 does.
    locations.sort(key=lambda loc: (-loc.position_base_m[2], loc.position_base_m[0],
                                    loc.position_base_m[1]))
    return [GridLocation(i + 1, loc.position_base_m, loc.posture_rad)
            for i, loc in enumerate(locations)]


def calibration_postures(geom: ArmGeometry, count: int = 5) -> list[np.ndarray]:
    """Postures for calibration, off the evaluation grid: the grid shifted by half a spacing
    in every axis, `count` points spread over it."""
    half = GRID_SPACING_M / 2
    shifted = grid_locations(geom, count=4 * count, offset_m=(half, half, half), seed=1)
    step = max(1, len(shifted) // count)
    return [loc.posture_rad for loc in shifted[::step][:count]]
