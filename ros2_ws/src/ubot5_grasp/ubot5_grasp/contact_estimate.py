"""Contact position and normal from one probe (thesis 6.2.2), ROS-free.

After the end-effector has pushed into the object with its virtual spring, tangential pushes
make it slide to two extreme positions about the minimum-energy configuration; the contact is
the mean of the positions recorded after the 2nd and 3rd pushes and the inward normal points
from it to the spring's equilibrium point (the spring pulls the end-effector toward the
equilibrium, which lies inside the object). The grasp is planar, so normals are horizontal.

The thesis's normal is sensitive to where friction lets the end-effector stop: a mean that
lies t to the side of the minimum-energy point tilts it by atan(t / d), d the spring's
deflection (2 cm). The chord normal is not: the two recorded positions lie on the surface, so
the chord between them is (for a cylinder exactly, for a smooth convex surface nearly)
perpendicular to the normal at its middle, whatever the asymmetry. It needs the positions to
be apart (`min_chord_m`), otherwise the thesis's normal stands in.

The sensed endpoint force gives a third normal: the force the object applies to the
end-effector points out of the object, so the inward normal is its opposite. Friction tilts
it by up to atan(mu), which is why the thesis preferred the displacement normal.

Positions [m], forces [N], base-frame 3-vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ubot5_grasp.wrench_residual import ResidualError, contact_angle_rad


class ContactEstimateError(ValueError):
    """Too few samples, non-finite values or no horizontal direction."""


def _points(values, what: str) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or len(array) == 0:
        raise ContactEstimateError(f"{what}: expected N x 3 values, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ContactEstimateError(f"{what}: NaN/Inf rejected")
    return array


def horizontal_unit(vector, what: str = "vector", min_norm: float = 1e-6) -> np.ndarray:
    """The horizontal part of `vector`, normalised (3-vector, z = 0)."""
    v = np.asarray(vector, dtype=float)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ContactEstimateError(f"{what}: expected 3 finite values")
    norm = float(np.hypot(v[0], v[1]))
    if norm < min_norm:
        raise ContactEstimateError(f"{what}: horizontal part {norm:.2e} too small for a "
                                   "direction")
    return np.array([v[0] / norm, v[1] / norm, 0.0])


@dataclass(frozen=True)
class ContactEstimate:
    """One arm's contact from one probe."""

    end_effector_m: np.ndarray  # estimated end-effector centre at the contact [m]
    contact_point_m: np.ndarray  # on the object's surface: centre + radius * normal [m]
    normal: np.ndarray  # unit inward normal used: the chord normal, else the thesis's
    displacement_normal: np.ndarray  # thesis: from the mean position to the equilibrium
    chord_normal: np.ndarray | None  # perpendicular to the recorded chord (None: too short)
    force_normal: np.ndarray | None  # unit inward normal from the endpoint force (None: no data)
    theta_rad: float  # contact angle of `normal` (wrench_residual.contact_angle_rad)
    spread_m: float  # distance between the recorded positions [m]


def displacement_contact(recorded_positions_m, equilibrium_m, sphere_radius_m: float,
                         min_normal_m: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """(end-effector position, inward normal): the mean of the recorded positions and the unit
    horizontal vector from it to the spring's equilibrium point."""
    points = _points(recorded_positions_m, "recorded positions")
    equilibrium = np.asarray(equilibrium_m, dtype=float)
    if equilibrium.shape != (3,) or not np.isfinite(equilibrium).all():
        raise ContactEstimateError("equilibrium: expected 3 finite values")
    if not (np.isfinite(sphere_radius_m) and sphere_radius_m >= 0):
        raise ContactEstimateError("sphere radius must be finite and >= 0")
    position = points.mean(axis=0)
    normal = horizontal_unit(equilibrium - position, "equilibrium - contact", min_normal_m)
    return position, normal


def chord_normal(recorded_positions_m, equilibrium_m, min_chord_m: float) -> np.ndarray | None:
    """Unit horizontal normal of the chord through the first and last recorded positions,
    pointing toward the equilibrium side; None when the chord is shorter than `min_chord_m`."""
    points = _points(recorded_positions_m, "recorded positions")
    chord = points[-1] - points[0]
    if len(points) < 2 or float(np.hypot(chord[0], chord[1])) < min_chord_m:
        return None
    normal = horizontal_unit(np.array([-chord[1], chord[0], 0.0]), "chord normal")
    toward = np.asarray(equilibrium_m, dtype=float) - points.mean(axis=0)
    return normal if float(normal @ toward) >= 0 else -normal


def force_normal(force_samples_n, min_force_n: float = 0.5) -> np.ndarray | None:
    """Inward normal from endpoint-force samples (force of the object on the end-effector):
    minus their mean's horizontal direction; None when the mean is below `min_force_n`."""
    if force_samples_n is None or len(force_samples_n) == 0:
        return None
    forces = _points(force_samples_n, "force samples")
    mean = forces.mean(axis=0)
    if float(np.hypot(mean[0], mean[1])) < min_force_n:
        return None
    return horizontal_unit(-mean, "mean force")


def estimate_contact(recorded_positions_m, equilibrium_m, sphere_radius_m: float,
                     force_samples_n=None, min_force_n: float = 0.5,
                     min_chord_m: float = 0.01, use_chord: bool = True) -> ContactEstimate:
    """The contact from the positions recorded after the 2nd and 3rd pushes (any number >= 1
    is accepted): the thesis's mean position and displacement normal, the chord normal (used
    when `use_chord` and the chord is long enough), and the force normal when force samples
    are given."""
    position, displacement = displacement_contact(recorded_positions_m, equilibrium_m,
                                                  sphere_radius_m)
    points = _points(recorded_positions_m, "recorded positions")
    spread = float(np.linalg.norm(points[-1] - points[0]))
    chord = chord_normal(points, equilibrium_m, min_chord_m)
    normal = chord if use_chord and chord is not None else displacement
    try:
        theta = contact_angle_rad(normal)
    except ResidualError as exc:
        raise ContactEstimateError(str(exc)) from exc
    return ContactEstimate(end_effector_m=position,
                           contact_point_m=position + sphere_radius_m * normal,
                           normal=normal, displacement_normal=displacement,
                           chord_normal=chord,
                           force_normal=force_normal(force_samples_n, min_force_n),
                           theta_rad=theta, spread_m=spread)
