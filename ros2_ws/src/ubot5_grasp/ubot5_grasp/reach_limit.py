"""Probe targets kept inside an arm's reach, ROS-free.

A balancing robot leans while it probes, so a probe planned from the goal can run beyond the
arm's reach in the tilting base frame; rather than refusing the target (the compliance
controller's workspace check fails the grasp with "limits reached"), the target is pulled
back toward the shoulder onto the reachable shell: the probe is shortened there.
Points [m], base frame.
"""

from __future__ import annotations

import numpy as np


class ReachLimitError(ValueError):
    """Non-finite input or a reach that leaves nothing to move in."""


def clamp_to_reach(point_m, shoulder_m, max_reach_m: float, margin_m: float = 0.005
                   ) -> tuple[np.ndarray, bool]:
    """(the point, or its projection onto the sphere of radius `max_reach_m - margin_m`
    about the shoulder along the shoulder-point line; True when it was moved)."""
    p = np.asarray(point_m, dtype=float)
    shoulder = np.asarray(shoulder_m, dtype=float)
    if p.shape != (3,) or shoulder.shape != (3,) or not (np.isfinite(p).all()
                                                         and np.isfinite(shoulder).all()):
        raise ReachLimitError("point and shoulder must be 3 finite values [m]")
    radius = float(max_reach_m) - float(margin_m)
    if not (np.isfinite(radius) and radius > 0.0):
        raise ReachLimitError(f"reach {max_reach_m!r} m minus margin {margin_m!r} m must be > 0")
    offset = p - shoulder
    distance = float(np.linalg.norm(offset))
    if distance <= radius:
        return p.copy(), False
    return shoulder + offset * (radius / distance), True
