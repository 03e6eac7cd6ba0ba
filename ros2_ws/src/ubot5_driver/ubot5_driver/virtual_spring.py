"""Virtual springs at an end-effector (thesis 5.2.2), ROS-free.

The end-effector is pulled toward an equilibrium point by
- a radial spring in the horizontal (base x-y) plane, stiffness `radial_stiffness_n_per_m`:
  f_xy = -k_r d_xy (low: the arm gives way to horizontal bumps);
- a nonlinear vertical spring: f_z = -k_up d_z above the equilibrium (d_z > 0, low, so the
  arm does not float up) and -k_down d_z below it (d_z < 0, high, so it does not sag);
- optional damping on the end-effector velocity, horizontal and vertical coefficients (the
  thesis saw oscillations at higher stiffness; in current mode the servo adds no damping);
- a cap on the magnitude of the total force.

d = end-effector position - equilibrium [m] in base axes (z up, REP 103); forces [N].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class SpringError(ValueError):
    """Invalid spring gains or a non-finite deflection / velocity."""


@dataclass(frozen=True)
class SpringGains:
    """Gains of the end-effector springs. Stiffness [N/m], damping [N s/m], force [N]."""

    radial_stiffness_n_per_m: float = 250.0
    vertical_stiffness_up_n_per_m: float = 250.0
    vertical_stiffness_down_n_per_m: float = 800.0
    horizontal_damping_n_s_per_m: float = 25.0
    vertical_damping_n_s_per_m: float = 25.0
    max_force_n: float = 25.0

    def __post_init__(self):
        for name in ("radial_stiffness_n_per_m", "vertical_stiffness_up_n_per_m",
                     "vertical_stiffness_down_n_per_m", "horizontal_damping_n_s_per_m",
                     "vertical_damping_n_s_per_m", "max_force_n"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise SpringError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.max_force_n <= 0:
            raise SpringError("max_force_n must be > 0")

    def stiffness_matrix_n_per_m(self, below: bool = False) -> np.ndarray:
        """Diagonal stiffness (x, y, z) [N/m]; `below`: the vertical spring's lower branch."""
        kz = self.vertical_stiffness_down_n_per_m if below else self.vertical_stiffness_up_n_per_m
        return np.diag([self.radial_stiffness_n_per_m, self.radial_stiffness_n_per_m, kz])


def _vector3(value, what: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (3,):
        raise SpringError(f"{what}: expected 3 values, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise SpringError(f"{what}: NaN/Inf rejected")
    return array


def spring_force_n(gains: SpringGains, deflection_m, velocity_m_s=None) -> np.ndarray:
    """Force of the springs (and dampers) on the end-effector [N], base axes.

    deflection_m: end-effector minus equilibrium [m]; velocity_m_s: end-effector velocity
    [m/s] (None: no damping term). The result's magnitude is capped at `max_force_n`.
    """
    d = _vector3(deflection_m, "deflection [m]")
    kz = gains.vertical_stiffness_up_n_per_m if d[2] > 0 else gains.vertical_stiffness_down_n_per_m
    force = np.array([-gains.radial_stiffness_n_per_m * d[0],
                      -gains.radial_stiffness_n_per_m * d[1],
                      -kz * d[2]])
    if velocity_m_s is not None:
        v = _vector3(velocity_m_s, "velocity [m/s]")
        force[:2] -= gains.horizontal_damping_n_s_per_m * v[:2]
        force[2] -= gains.vertical_damping_n_s_per_m * v[2]
    magnitude = math.sqrt(float(force @ force))
    if magnitude > gains.max_force_n:
        force *= gains.max_force_n / magnitude
    return force
