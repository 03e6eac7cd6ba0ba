"""Magnitude and direction errors with the thesis's convention (Figure 3.3).

Altitude phi is the angle above the horizontal plane; azimuth theta is measured from +y
towards +x in the base frame, so +x is (phi 0, theta 90 deg) as in the thesis's example.
For references along +-z the reference azimuth is taken as 0, as the thesis does.
"""

from __future__ import annotations

import numpy as np

DIRECTIONS = {"+X": (1, 0, 0), "-X": (-1, 0, 0), "+Y": (0, 1, 0), "-Y": (0, -1, 0),
              "+Z": (0, 0, 1), "-Z": (0, 0, -1)}


def altitude_azimuth_deg(force_n: np.ndarray) -> tuple[float, float]:
    x, y, z = force_n
    norm = float(np.linalg.norm(force_n))
    if norm == 0.0:
        return 0.0, 0.0
    return float(np.degrees(np.arcsin(np.clip(z / norm, -1, 1)))), float(
        np.degrees(np.arctan2(x, y)))


def wrap_deg(angle: float) -> float:
    return (angle + 180.0) % 360.0 - 180.0


def direction_errors_deg(estimate_n: np.ndarray, reference_n: np.ndarray) -> dict:
    """Altitude error, azimuth error and the total angle between the two forces [deg]."""
    alt_e, az_e = altitude_azimuth_deg(estimate_n)
    alt_r, az_r = altitude_azimuth_deg(reference_n)
    vertical_reference = abs(alt_r) > 89.999
    if vertical_reference:
        az_r = 0.0
    norm = np.linalg.norm(estimate_n) * np.linalg.norm(reference_n)
    angle = 180.0 if norm == 0 else float(np.degrees(np.arccos(np.clip(
        np.dot(estimate_n, reference_n) / norm, -1.0, 1.0))))
    return {"altitude_error_deg": alt_e - alt_r, "azimuth_error_deg": wrap_deg(az_e - az_r),
            "direction_error_deg": angle}


def summarise(samples: list[dict], load_n: float) -> dict:
    """Metrics for one load over all locations and directions."""
    magnitudes = np.array([s["magnitude_n"] for s in samples])
    angles = np.array([s["direction_error_deg"] for s in samples])
    return {
        "samples": len(samples),
        "mean_magnitude_n": float(magnitudes.mean()),
        "mean_abs_magnitude_error_n": float(np.abs(magnitudes - load_n).mean()),
        "mean_abs_magnitude_error_fraction": float(np.abs(magnitudes - load_n).mean() / load_n),
        "median_direction_error_deg": float(np.median(angles)),
        "p95_direction_error_deg": float(np.percentile(angles, 95)),
        "max_direction_error_deg": float(angles.max()),
    }
