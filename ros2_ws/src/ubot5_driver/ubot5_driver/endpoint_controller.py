"""Endpoint position control by pseudo-inverse Jacobian steps (thesis Appendix B), ROS-free.

Each servo cycle the reference end-effector position moves toward the target by
speed * dt along d = (target - x) / |target - x| (never past it); the joint step is

    dq = J# dx + (I - J# J) k_null (q_posture - q) dt

with J# the damped pseudo-inverse of the 3 x 4 linear Jacobian. The second term is the
null-space posture term that resolves the redundancy of the 4-DOF arm (the thesis left it
unresolved): it pulls the joints toward a preferred posture without moving the end-effector
(to first order). The joint steps are added to the joint position references, as in the
thesis, and the references are clipped to the joint limits.

`Workspace` says which targets the arm can reach: a shell around the shoulder between
`min_reach_m` and the straight-arm reach minus a margin, above the floor.
Units: [m], [rad], [s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class EndpointTargetError(ValueError):
    """A target that is not finite or outside the arm's workspace."""


@dataclass(frozen=True)
class Workspace:
    """Reachable end-effector positions of one arm, base frame [m]."""

    shoulder_m: np.ndarray
    max_reach_m: float
    min_reach_m: float
    min_height_m: float

    def check(self, point_m, what: str = "target") -> np.ndarray:
        """The point as an array; EndpointTargetError if non-finite or out of reach."""
        p = np.asarray(point_m, dtype=float)
        if p.shape != (3,):
            raise EndpointTargetError(f"{what}: expected 3 coordinates, got shape {p.shape}")
        if not np.isfinite(p).all():
            raise EndpointTargetError(f"{what}: NaN/Inf rejected")
        distance = float(np.linalg.norm(p - self.shoulder_m))
        if distance > self.max_reach_m:
            raise EndpointTargetError(
                f"{what} ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m is {distance:.3f} m from the "
                f"shoulder, beyond the reach {self.max_reach_m:.3f} m")
        if distance < self.min_reach_m:
            raise EndpointTargetError(
                f"{what} ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m is {distance:.3f} m from the "
                f"shoulder, closer than {self.min_reach_m:.3f} m")
        if p[2] < self.min_height_m:
            raise EndpointTargetError(
                f"{what} z = {p[2]:.3f} m is below the lowest end-effector height "
                f"{self.min_height_m:.3f} m (floor)")
        return p


def damped_pseudo_inverse(jacobian: np.ndarray, damping_m: float = 1e-3) -> np.ndarray:
    """J^T (J J^T + lambda^2 I)^-1 (4 x 3) for a 3 x 4 Jacobian; lambda in [m]."""
    j = np.asarray(jacobian, dtype=float)
    jjt = j @ j.T + (damping_m ** 2) * np.eye(j.shape[0])
    return j.T @ np.linalg.solve(jjt, np.eye(j.shape[0]))


def endpoint_step_rad(jacobian, endpoint_m, target_m, speed_m_s: float, dt_s: float,
                      q_rad, posture_rad=None, null_space_gain_per_s: float = 0.0,
                      damping_m: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """One servo cycle: (joint step dq [rad], commanded endpoint displacement dx [m])."""
    j = np.asarray(jacobian, dtype=float)
    error = np.asarray(target_m, dtype=float) - np.asarray(endpoint_m, dtype=float)
    distance = float(np.linalg.norm(error))
    step = min(speed_m_s * dt_s, distance)
    dx = error * (step / distance) if distance > 1e-12 else np.zeros(3)
    j_pinv = damped_pseudo_inverse(j, damping_m)
    dq = j_pinv @ dx
    if posture_rad is not None and null_space_gain_per_s > 0:
        null = np.eye(j.shape[1]) - j_pinv @ j
        pull = null_space_gain_per_s * dt_s * (np.asarray(posture_rad, float)
                                               - np.asarray(q_rad, float))
        dq = dq + null @ pull
    return dq, dx

