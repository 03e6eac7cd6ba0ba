"""Vectors of the tilting base frame in a gravity-aligned frame, and gravity in base axes.

The gravity-aligned frame (`base_stabilized` by default, as in the hector/REP 120 family of
names: base_link without its roll and pitch) has base_link's origin and yaw, z up against
gravity, x the base's x projected on the horizontal plane. With the base's roll phi and
pitch theta (ZYX Euler angles, REP 103), a vector v_base has the coordinates
v_stabilized = R_y(theta) R_x(phi) v_base, and gravity in base axes is
R_x(phi)^T R_y(theta)^T (0, 0, -g).

`TiltGate` keeps the newest tilt with its sensor stamp and hands out the rotation only for a
sample stamped within `max_age_s` of it (either side: the IMU and the joint samples arrive
in either order), never for a NaN tilt. ROS-free; SI units.
"""

from __future__ import annotations

import math

import numpy as np

GRAVITY_M_S2 = 9.81


class StaleTiltError(ValueError):
    """No usable tilt for a sample: none yet, non-finite, or too far from the sample's stamp."""


def rotation_stabilized_from_base(roll_rad: float, pitch_rad: float) -> np.ndarray:
    """R (3 x 3) with v_stabilized = R @ v_base, for the base's roll and pitch [rad]."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    r_x = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    r_y = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    return r_y @ r_x


def gravity_in_base_m_s2(roll_rad: float, pitch_rad: float,
                         gravity_m_s2: float = GRAVITY_M_S2) -> np.ndarray:
    """Gravity [m/s^2] in base_link axes for the base's roll and pitch [rad]."""
    return rotation_stabilized_from_base(roll_rad, pitch_rad).T @ np.array(
        [0.0, 0.0, -gravity_m_s2])


class TiltGate:
    """The newest base tilt and the rotation it gives, for samples close enough in time."""

    def __init__(self, max_age_s: float):
        if not (math.isfinite(max_age_s) and max_age_s > 0):
            raise ValueError("max_age_s must be a positive number of seconds")
        self.max_age_s = max_age_s
        self._stamp_s: float | None = None
        self._tilt = (math.nan, math.nan)
        self._rotation = np.eye(3)

    def set_tilt(self, stamp_s: float, roll_rad: float, pitch_rad: float) -> None:
        """The tilt [rad] estimated at the sensor stamp [s]. A NaN tilt is kept (as unusable)."""
        self._stamp_s = float(stamp_s)
        self._tilt = (float(roll_rad), float(pitch_rad))
        if all(math.isfinite(v) for v in self._tilt):
            self._rotation = rotation_stabilized_from_base(*self._tilt)

    @property
    def tilt_rad(self) -> tuple[float, float]:
        """(roll, pitch) [rad] of the newest tilt (NaN before the first)."""
        return self._tilt

    def rotation_for(self, stamp_s: float) -> np.ndarray:
        """R (v_stabilized = R v_base) for a sample stamped `stamp_s` [s]; StaleTiltError when
        there is no finite tilt within `max_age_s` of it."""
        if self._stamp_s is None:
            raise StaleTiltError("no tilt received yet")
        if not all(math.isfinite(v) for v in self._tilt):
            raise StaleTiltError("the tilt is NaN/Inf")
        age = abs(float(stamp_s) - self._stamp_s)
        if not age <= self.max_age_s:
            raise StaleTiltError(f"tilt {1000 * age:.0f} ms from the sample (max "
                                 f"{1000 * self.max_age_s:.0f} ms)")
        return self._rotation

    def to_stabilized(self, stamp_s: float, vectors_base) -> np.ndarray:
        """Vectors (..., 3) in base axes -> gravity-aligned axes, for a sample at `stamp_s`."""
        return np.asarray(vectors_base, dtype=float) @ self.rotation_for(stamp_s).T
