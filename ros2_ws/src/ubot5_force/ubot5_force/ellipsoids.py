"""Force and velocity ellipsoids and their plane cuts (thesis chapter 4, Appendix A).

For a linear end-effector Jacobian J (3 x n) and unit-norm joint inputs:

* velocity ellipsoid  {v = J qdot : |qdot| <= 1} = {v : v^T (J J^T)^-1 v <= 1},
  shape matrix A = J J^T;
* force ellipsoid     {f : |J^T f| <= 1}        = {f : f^T (J J^T) f <= 1},
  shape matrix A = (J J^T)^-1.

The principal axes are the eigenvectors of A; the thesis calls A's eigenvalues the "relative
amplifications" (`Ellipsoid.amplification`), and the semi-axis lengths (centre to surface)
are their square roots (`Ellipsoid.semi_axes`). Units: force [N per N m of joint torque],
velocity [(m/s) per (rad/s)].

The ellipse cut by a plane through the centre with orthonormal basis P (3 x 2) is
{P u : u^T (P^T A^-1 P) u <= 1}; its semi-axes are 1 / sqrt(eig(P^T A^-1 P)). It is computed
without inverting a possibly singular J J^T:

* force:    P^T A^-1 P = P^T (J J^T) P directly;
* velocity: with the plane's unit normal n and G = J J^T, (P^T G^-1 P)^-1 is the Schur
  complement S = P^T G P - (P^T G n)(n^T G P) / (n^T G n) (block inversion), so the semi-axes
  are sqrt(eig(S)); when n^T G n = 0 (the ellipsoid is flat in the plane) S = P^T G P, the
  limit of a regularised G.

"Major axis" and "minor axis" mean these semi-axis lengths (the thesis measures the distance
from the centre to the intersection point). Singular J J^T: a force along a null direction of
J^T is held by the structure with no joint torque at all, so the force ellipsoid is unbounded
there and the torque sensors cannot see that force. Such axes are reported as +inf (eigenvalues
below `rcond` times the trace of J J^T count as zero); they are the worst possible sensing and
lose every minimisation. Velocity axes in those directions are 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FORCE = "force"
VELOCITY = "velocity"
KINDS = (FORCE, VELOCITY)
RCOND = 1e-12


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise ValueError(f"kind must be 'force' or 'velocity', not {kind!r}")


def gram(jac) -> np.ndarray:
    """J J^T for Jacobians of shape (..., 3, n): the velocity ellipsoid's shape matrix."""
    jac = np.asarray(jac, dtype=float)
    return np.einsum("...ik,...jk->...ij", jac, jac)


def sym3_eigvalsh(matrix) -> np.ndarray:
    """Eigenvalues (ascending) of symmetric 3 x 3 matrices (..., 3, 3), in closed form.

    The roots of the characteristic cubic (Appendix A) by the trigonometric method: with
    q = tr(A)/3, p = sqrt(tr((A - qI)^2)/6) and B = (A - qI)/p, the eigenvalues are
    q + 2p cos(acos(det(B)/2)/3 + 2 pi k/3). Vectorised and much faster than a batched eigh;
    absolute accuracy about machine epsilon times the largest eigenvalue.
    """
    a = np.asarray(matrix, dtype=float)
    a00, a11, a22 = a[..., 0, 0], a[..., 1, 1], a[..., 2, 2]
    a01, a02, a12 = a[..., 0, 1], a[..., 0, 2], a[..., 1, 2]
    q = (a00 + a11 + a22) / 3
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = np.sqrt((b00**2 + b11**2 + b22**2 + 2 * (a01**2 + a02**2 + a12**2)) / 6)
    safe = np.where(p > 0, p, 1.0)
    det = (b00 * (b11 * b22 - a12**2) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02)) / safe**3
    phi = np.arccos(np.clip(det / 2, -1.0, 1.0)) / 3
    big = q + 2 * p * np.cos(phi)
    small = q + 2 * p * np.cos(phi + 2 * np.pi / 3)
    return np.stack((small, 3 * q - big - small, big), axis=-1)


def smallest_singular_value(jac=None, *, gram_matrix=None) -> np.ndarray:
    """sigma_min of 3 x n Jacobians: the shortest velocity-ellipsoid semi-axis [m/rad]."""
    g = gram(jac) if gram_matrix is None else np.asarray(gram_matrix, dtype=float)
    return np.sqrt(np.maximum(sym3_eigvalsh(g)[..., 0], 0.0))


@dataclass(frozen=True)
class Ellipsoid:
    """Principal axes of a force or velocity ellipsoid, largest semi-axis first."""

    kind: str
    axes: np.ndarray  # (..., 3, 3): column k is the unit direction of semi-axis k
    amplification: np.ndarray  # (..., 3): eigenvalues of J J^T (velocity) or (J J^T)^-1 (force)
    semi_axes: np.ndarray  # (..., 3): sqrt(amplification) [N/(N m)] or [(m/s)/(rad/s)]


def ellipsoid(jac, kind: str, rcond: float = RCOND) -> Ellipsoid:
    """Force or velocity ellipsoid of Jacobian(s) `jac` (..., 3, n), by eigen-decomposition."""
    _check_kind(kind)
    g = gram(jac)
    lam, vec = np.linalg.eigh(g)  # ascending
    lam = np.maximum(lam, 0.0)
    tiny = rcond * np.trace(g, axis1=-2, axis2=-1)[..., None]
    if kind == VELOCITY:
        amp, axes = lam[..., ::-1], vec[..., ::-1]
    else:
        with np.errstate(divide="ignore"):
            amp = np.where(lam > tiny, 1.0 / np.where(lam > tiny, lam, 1.0), np.inf)
        axes = vec
    return Ellipsoid(kind=kind, axes=axes, amplification=amp, semi_axes=np.sqrt(amp))


def plane_basis(normal=None) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal basis P (3 x 2) of the plane with `normal`, and the unit normal.

    `normal` None or the zero vector means the horizontal plane: P = (x, y), n = z. Otherwise
    P's first column is the base x axis projected into the plane (the y axis if x is normal to
    the plane) and the second is n x P1.
    """
    if normal is None or np.linalg.norm(normal) < 1e-12:
        return np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 0.0, 1.0])
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    seed = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    p1 = seed - n * (n @ seed)
    p1 /= np.linalg.norm(p1)
    return np.column_stack((p1, np.cross(n, p1))), n


@dataclass(frozen=True)
class EllipseCut:
    """The ellipse cut from an ellipsoid by a plane through its centre."""

    kind: str
    major: np.ndarray  # (...): major semi-axis length (+inf for an unbounded force ellipse)
    minor: np.ndarray  # (...): minor semi-axis length
    major_direction: np.ndarray  # (..., 3): unit direction of the major axis, base frame
    minor_direction: np.ndarray  # (..., 3)


def _sym2_eig(a, b, c):
    """Eigen-decomposition of [[a, b], [b, c]], elementwise: (small, big, v_small, v_big)."""
    mean, half = 0.5 * (a + c), 0.5 * (a - c)
    radius = np.hypot(half, b)
    angle = 0.5 * np.arctan2(b, half)  # direction of the big eigenvalue
    v_big = np.stack((np.cos(angle), np.sin(angle)), axis=-1)
    v_small = np.stack((-np.sin(angle), np.cos(angle)), axis=-1)
    return mean - radius, mean + radius, v_small, v_big


def plane_cut(kind: str, jac=None, normal=None, *, gram_matrix=None,
              rcond: float = RCOND) -> EllipseCut:
    """Exact ellipse cut from the force or velocity ellipsoid by the plane through its centre.

    Give Jacobians `jac` (..., 3, n) or their `gram_matrix` J J^T (..., 3, 3). `normal` as in
    `plane_basis` (default horizontal). Vectorised: closed-form 2 x 2 eigenvalues.
    """
    _check_kind(kind)
    g = gram(jac) if gram_matrix is None else np.asarray(gram_matrix, dtype=float)
    basis, n = plane_basis(normal)
    if normal is None or np.allclose(n, (0.0, 0.0, 1.0)):
        gpp, gpn, gnn = g[..., :2, :2], g[..., :2, 2], g[..., 2, 2]
    else:
        gpp = np.einsum("ia,...ij,jb->...ab", basis, g, basis)
        gpn = np.einsum("ia,...ij,j->...a", basis, g, n)
        gnn = np.einsum("i,...ij,j->...", n, g, n)
    tiny = rcond * np.trace(g, axis1=-2, axis2=-1)
    if kind == FORCE:
        small, big, v_small, v_big = _sym2_eig(gpp[..., 0, 0], gpp[..., 0, 1], gpp[..., 1, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            major = np.where(small > tiny, 1.0 / np.sqrt(np.maximum(small, tiny)), np.inf)
            minor = np.where(big > tiny, 1.0 / np.sqrt(np.maximum(big, tiny)), np.inf)
        d_major, d_minor = v_small, v_big
    else:
        flat = gnn <= tiny
        inv = np.where(flat, 0.0, 1.0 / np.where(flat, 1.0, gnn))
        s00 = gpp[..., 0, 0] - gpn[..., 0] ** 2 * inv
        s01 = gpp[..., 0, 1] - gpn[..., 0] * gpn[..., 1] * inv
        s11 = gpp[..., 1, 1] - gpn[..., 1] ** 2 * inv
        small, big, v_small, v_big = _sym2_eig(s00, s01, s11)
        major, minor = np.sqrt(np.maximum(big, 0.0)), np.sqrt(np.maximum(small, 0.0))
        d_major, d_minor = v_big, v_small
    return EllipseCut(kind=kind, major=major, minor=minor,
                      major_direction=d_major @ basis.T, minor_direction=d_minor @ basis.T)


def sampled_major_axis(kind: str, jac=None, normal=None, n_directions: int = 36, *,
                       gram_matrix=None) -> tuple[np.ndarray, np.ndarray]:
    """The thesis's estimate of the major semi-axis: the longest of `n_directions` rays.

    Rays from the centre at angles pi k / n (k = 0 .. n-1; the ellipse is centrally symmetric)
    in the plane are intersected with the ellipsoid {x : x^T A^-1 x <= 1}: the ray along unit
    u meets it at distance 1 / sqrt(u^T A^-1 u). A^-1 is J J^T for force and (J J^T)^+ for
    velocity (a pseudo-inverse: meaningful only for a non-singular velocity ellipsoid, which
    `plane_cut` does not need). The estimate never exceeds `plane_cut(...).major` and converges
    to it as n grows. Returns (estimate, direction).
    """
    _check_kind(kind)
    g = gram(jac) if gram_matrix is None else np.asarray(gram_matrix, dtype=float)
    precision = g if kind == FORCE else np.linalg.pinv(g, hermitian=True)
    basis, _ = plane_basis(normal)
    theta = np.pi * np.arange(n_directions) / n_directions
    rays = np.cos(theta)[:, None] * basis[:, 0] + np.sin(theta)[:, None] * basis[:, 1]
    quad = np.einsum("ki,...ij,kj->...k", rays, precision, rays)
    with np.errstate(divide="ignore"):
        radius = np.where(quad > 0, 1.0 / np.sqrt(np.maximum(quad, 1e-300)), np.inf)
    best = np.argmax(radius, axis=-1)
    return np.take_along_axis(radius, best[..., None], axis=-1)[..., 0], rays[best]
