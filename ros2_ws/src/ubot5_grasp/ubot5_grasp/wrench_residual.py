"""The grasp controller's objective (thesis 6.1): the squared wrench residual of two contacts.

Contacts are frictionless points in the horizontal grasp plane that push with unit force along
the inward normal. Contact i sits at angle theta_i on the object (Figure 6.1): its outward
normal is u(theta_i) = (cos theta_i, sin theta_i) and its wrench on the object is
w_i = -(cos theta_i, sin theta_i, 0). The residual rho is the mean wrench and

    epsilon = rho^T rho = 1/4 [(cos th1 + cos th2)^2 + (sin th1 + sin th2)^2]
            = (1 + cos(th1 - th2)) / 2,

0 for antipodal contacts (force closure with friction), 1 when both push the same way.
Its 1 x 2 Jacobian J = [d eps/d th1, d eps/d th2] and pseudo-inverse J# = J^T / (J J^T) give
the step d theta = J# d eps for a chosen (negative) d eps.

ROS-free; angles [rad], positions [m], base-frame x-y components of 3-vectors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class ResidualError(ValueError):
    """Non-finite or degenerate input (a zero normal, a non-positive step limit, ...)."""


def _horizontal_unit(vector, what: str) -> np.ndarray:
    v = np.asarray(vector, dtype=float)
    if v.shape not in ((2,), (3,)) or not np.isfinite(v).all():
        raise ResidualError(f"{what}: expected 2 or 3 finite components, got {vector!r}")
    xy = v[:2]
    norm = float(np.hypot(xy[0], xy[1]))
    if norm < 1e-9:
        raise ResidualError(f"{what}: no horizontal component")
    return xy / norm


def contact_angle_rad(inward_normal) -> float:
    """theta of a contact from its inward normal (pointing into the object) [rad], in (-pi, pi].

    The wrench of the contact is the inward normal, -u(theta); only its horizontal part counts.
    """
    n = _horizontal_unit(inward_normal, "inward normal")
    return math.atan2(-n[1], -n[0])


def inward_normal(theta_rad: float) -> np.ndarray:
    """Unit inward normal (3-vector, z = 0) of a contact at `theta_rad`."""
    return np.array([-math.cos(theta_rad), -math.sin(theta_rad), 0.0])


def residual(theta1_rad: float, theta2_rad: float) -> np.ndarray:
    """The wrench residual rho = (w1 + w2) / 2 = (f_x, f_y, m_z)."""
    return 0.5 * np.array([-math.cos(theta1_rad) - math.cos(theta2_rad),
                           -math.sin(theta1_rad) - math.sin(theta2_rad), 0.0])


def epsilon(theta1_rad: float, theta2_rad: float) -> float:
    """The squared wrench residual rho^T rho, in [0, 1]."""
    c = math.cos(theta1_rad) + math.cos(theta2_rad)
    s = math.sin(theta1_rad) + math.sin(theta2_rad)
    return 0.25 * (c * c + s * s)


def epsilon_jacobian(theta1_rad: float, theta2_rad: float) -> np.ndarray:
    """[d eps/d theta1, d eps/d theta2] (thesis 6.1), shape (2,)."""
    c = math.cos(theta1_rad) + math.cos(theta2_rad)
    s = math.sin(theta1_rad) + math.sin(theta2_rad)
    return 0.5 * np.array([s * math.cos(theta1_rad) - c * math.sin(theta1_rad),
                           s * math.cos(theta2_rad) - c * math.sin(theta2_rad)])


def pseudo_inverse(jacobian) -> np.ndarray:
    """J# = J^T (J J^T)^-1 of a 1 x 2 Jacobian, shape (2,); zeros where J vanishes."""
    j = np.asarray(jacobian, dtype=float)
    if j.shape != (2,) or not np.isfinite(j).all():
        raise ResidualError(f"jacobian: expected 2 finite values, got {jacobian!r}")
    norm_sq = float(j @ j)
    if norm_sq < 1e-18:
        return np.zeros(2)
    return j / norm_sq


def residual_step_rad(theta1_rad: float, theta2_rad: float, gain: float = 1.0,
                      max_step_rad: float = math.radians(25.0)) -> np.ndarray:
    """d theta = J# d eps with d eps = -gain * eps, each component clipped to +-max_step_rad.

    The minimum-norm step moves both contacts by equal and opposite angles (epsilon depends on
    theta1 - theta2 only). gain 1 is the Newton step of the linearised residual (it halves the
    angle from antipodal); gain 2 would reach it exactly for small angles. Clipping keeps the
    direction of the step and scales both components together.
    """
    if not (math.isfinite(gain) and gain > 0):
        raise ResidualError(f"gain must be finite and > 0, got {gain!r}")
    if not (math.isfinite(max_step_rad) and max_step_rad > 0):
        raise ResidualError(f"max_step_rad must be finite and > 0, got {max_step_rad!r}")
    eps = epsilon(theta1_rad, theta2_rad)
    step = pseudo_inverse(epsilon_jacobian(theta1_rad, theta2_rad)) * (-gain * eps)
    largest = float(np.max(np.abs(step)))
    if largest > max_step_rad:
        step *= max_step_rad / largest
    return step


def wrap_angle_rad(angle: float) -> float:
    """The angle in (-pi, pi]."""
    wrapped = math.atan2(math.sin(angle), math.cos(angle))
    return math.pi if wrapped == -math.pi else wrapped


@dataclass(frozen=True)
class CircleFit:
    """The circle of end-effector centres touching a convex object: centre [m] (x, y) and
    radius [m] (object radius + end-effector radius, for a cylinder)."""

    center_xy_m: np.ndarray
    radius_m: float
    from_normals: bool  # False: the fallback (midpoint, half the distance) was used


def fit_contact_circle(points_m, inward_normals, min_radius_m: float = 0.02,
                       max_radius_m: float = 0.6) -> CircleFit:
    """The circle through contact positions whose inward normals point at its centre.

    Least squares over (c_x, c_y, r) of p_i + r n_i = c for the contacts' end-effector
    positions p_i and unit inward normals n_i (horizontal parts). With two contacts: four
    equations, three unknowns; well posed unless the normals are parallel. A radius outside
    [min_radius_m, max_radius_m] (parallel normals, or normals pointing apart) falls back to
    the midpoint of the contacts and half their distance.
    """
    points = [np.asarray(p, dtype=float)[:2] for p in points_m]
    normals = [_horizontal_unit(n, f"normal {i}") for i, n in enumerate(inward_normals)]
    if len(points) != len(normals) or len(points) < 2:
        raise ResidualError("need at least two contacts, each with a point and a normal")
    if not all(np.isfinite(p).all() for p in points):
        raise ResidualError("contact points must be finite")
    rows, rhs = [], []
    for p, n in zip(points, normals):
        rows += [[1.0, 0.0, -n[0]], [0.0, 1.0, -n[1]]]
        rhs += [p[0], p[1]]
    a, b = np.array(rows), np.array(rhs)
    solution, *_ = np.linalg.lstsq(a, b, rcond=None)
    radius = float(solution[2])
    if np.linalg.matrix_rank(a) == 3 and min_radius_m <= radius <= max_radius_m:
        return CircleFit(solution[:2].copy(), radius, True)
    stacked = np.array(points)
    center = stacked.mean(axis=0)
    half = float(np.mean(np.linalg.norm(stacked - center, axis=1)))
    return CircleFit(center, max(half, min_radius_m), False)
