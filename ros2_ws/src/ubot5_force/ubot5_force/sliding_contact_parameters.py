"""The sliding-contact normal's node parameters (sliding_contact), shared by the nodes that
detect contacts (compliance controller, force estimator)."""

from __future__ import annotations

import math

from ubot5_force.sliding_contact import SlidingContactConfig


def declare_sliding_parameters(declare) -> dict:
    """Declare them with `declare(name, default, description, lo, hi)` (e.g.
    functools.partial(declare_described, node)); their values by name."""
    return {
        "contact_sliding_window_s": declare(
            "contact_sliding_window_s", 0.0,
            "contact normal of a sliding end-effector: the part of the force perpendicular to "
            "its displacement over this window (friction tilts the force) [s]; 0 = off, the "
            "normal is force / |force|", 0.0, 5.0),
        "contact_sliding_min_m": declare(
            "contact_sliding_min_m", 0.005,
            "least displacement over the window that counts as sliding [m]", 1e-4, 0.5),
        "contact_max_friction_angle_deg": declare(
            "contact_max_friction_angle_deg", 60.0,
            "largest turn of the normal from force / |force| (friction coefficient <= its "
            "tangent) [deg]", 1.0, 89.0),
    }


def sliding_config(params: dict) -> SlidingContactConfig:
    """The detector's SlidingContactConfig from the declared values."""
    return SlidingContactConfig(
        window_s=params["contact_sliding_window_s"],
        min_slide_m=params["contact_sliding_min_m"],
        max_friction_angle_rad=math.radians(params["contact_max_friction_angle_deg"]))
