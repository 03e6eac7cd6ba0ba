"""Winding-temperature model and thermal current limit per motor (thesis 2.5.3).

First-order I^2 t model per winding: tau dT/dt = I^2 R Rth - (T - T_ambient), with R the
winding resistance, Rth its thermal resistance and tau its thermal time constant (nominal
actuator table). `update` integrates it exactly for currents held over the step.

Allowed current: the largest current that, held for `horizon_s`, keeps the predicted winding
temperature at or below the limit T_lim:

    I_allowed^2 = (T_lim - T_a - (T - T_a) a) / (R Rth (1 - a)),   a = exp(-horizon / tau)

so a cold motor may draw well above its continuous rating for a while, and the allowance
shrinks as the winding heats. The limit temperature defaults to the steady state of the
continuous rating, T_a + I_c^2 R Rth (capped at the winding maximum): with the table's
winding-only thermal resistance the 125 C maximum would be reached in steady state only at
~1.4x the datasheet rating (the housing path is not modelled), so the datasheet rating stays
the long-run limit: at T = T_lim the allowance is exactly I_c. Never above the H-bridge's
continuous 3 A (the servo's own hardware limit); 0 when the winding is already over T_lim.

ROS-free; arrays in `joint_names` order; temperatures [C], currents [A], times [s].
"""

from __future__ import annotations

import numpy as np
from ubot5_description.actuators import ActuatorTable


class ThermalModelError(ValueError):
    """Wrong lengths, NaN/Inf or a non-positive time step."""


class ThermalModel:
    """Winding temperatures of a set of motors, starting at ambient."""

    def __init__(self, table: ActuatorTable, joint_names=None, horizon_s: float = 5.0,
                 limit_temperature_c=None, ambient_c: float | None = None):
        names = tuple(joint_names) if joint_names is not None else tuple(table.joint_names)
        sub = table.subset(names)
        if not (np.isfinite(horizon_s) and horizon_s > 0):
            raise ThermalModelError(f"horizon_s must be > 0, got {horizon_s}")
        self.joint_names = names
        self.ambient_c = float(sub.ambient_temperature_c if ambient_c is None else ambient_c)
        self.resistance_ohm = np.asarray(sub.winding_resistance_ohm, dtype=float)
        self.thermal_resistance_k_per_w = np.asarray(sub.winding_thermal_resistance_k_per_w,
                                                     dtype=float)
        self.time_constant_s = np.asarray(sub.winding_thermal_time_constant_s, dtype=float)
        self.max_temperature_c = np.asarray(sub.max_winding_temperature_c, dtype=float)
        self.continuous_current_a = np.asarray(sub.continuous_current_a, dtype=float)
        self.hbridge_limit_a = float(sub.hbridge_continuous_current_a)
        self.horizon_s = float(horizon_s)
        self._rise_per_a2 = self.resistance_ohm * self.thermal_resistance_k_per_w  # [K/A^2]
        if limit_temperature_c is None:
            rated = self.ambient_c + self._rise_per_a2 * self.continuous_current_a ** 2
            self.limit_temperature_c = np.minimum(rated, self.max_temperature_c)
        else:
            limit = np.broadcast_to(np.asarray(limit_temperature_c, dtype=float),
                                    (len(names),)).copy()
            if not np.all(np.isfinite(limit) & (limit > self.ambient_c)):
                raise ThermalModelError("limit temperatures must be finite and above ambient")
            self.limit_temperature_c = np.minimum(limit, self.max_temperature_c)
        self._a_horizon = np.exp(-self.horizon_s / self.time_constant_s)
        self._temperature_c = np.full(len(names), self.ambient_c)

    @property
    def temperatures_c(self) -> np.ndarray:
        """Modelled winding temperatures [C] (a copy)."""
        return self._temperature_c.copy()

    def reset(self, temperatures_c=None) -> None:
        """Back to ambient (or to the given temperatures [C])."""
        if temperatures_c is None:
            self._temperature_c.fill(self.ambient_c)
        else:
            self._temperature_c[:] = self._checked(temperatures_c, "temperatures [C]")

    def _checked(self, values, what: str) -> np.ndarray:
        array = np.asarray(values, dtype=float)
        if array.shape != (len(self.joint_names),):
            raise ThermalModelError(f"{what}: expected {len(self.joint_names)} values, got "
                                    f"shape {array.shape}")
        if not np.all(np.isfinite(array)):
            raise ThermalModelError(f"{what}: NaN/Inf rejected")
        return array

    def steady_state_c(self, currents_a) -> np.ndarray:
        """Winding temperature each constant current settles at [C]."""
        current = self._checked(currents_a, "currents [A]")
        return self.ambient_c + self._rise_per_a2 * current ** 2

    def update(self, currents_a, dt_s: float) -> np.ndarray:
        """Advance by `dt_s` [s] with the motor currents [A] held; returns the temperatures."""
        current = self._checked(currents_a, "currents [A]")
        if not (np.isfinite(dt_s) and dt_s > 0):
            raise ThermalModelError(f"dt_s must be > 0, got {dt_s}")
        a = np.exp(-dt_s / self.time_constant_s)
        target = self.ambient_c + self._rise_per_a2 * current ** 2
        self._temperature_c = target + (self._temperature_c - target) * a
        return self._temperature_c.copy()

    def allowed_current_a(self) -> np.ndarray:
        """Current limit [A] per motor: held for `horizon_s` it keeps the predicted winding
        temperature at or below `limit_temperature_c`; within [0, H-bridge 3 A]."""
        a = self._a_horizon
        headroom = (self.limit_temperature_c - self.ambient_c
                    - (self._temperature_c - self.ambient_c) * a)
        allowed_sq = np.maximum(headroom, 0.0) / (self._rise_per_a2 * (1.0 - a))
        return np.minimum(np.sqrt(allowed_sq), self.hbridge_limit_a)

    def time_to_limit_s(self, currents_a) -> np.ndarray:
        """Closed form: how long each constant current [A] may flow from the present state
        before its allowance drops below it [s] (inf when never; 0 when already)."""
        current = np.abs(self._checked(currents_a, "currents [A]"))
        a = self._a_horizon
        # Allowance falls below I when T exceeds T* = T_a + (T_lim - T_a - I^2 k (1 - a)) / a.
        rise_star = (self.limit_temperature_c - self.ambient_c
                     - current ** 2 * self._rise_per_a2 * (1.0 - a)) / a
        rise_now = self._temperature_c - self.ambient_c
        rise_ss = current ** 2 * self._rise_per_a2
        out = np.full(current.shape, np.inf)
        over_bridge = current > self.hbridge_limit_a
        already = (rise_now >= rise_star) | over_bridge
        heading = ~already & (rise_ss > rise_star)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = (rise_ss - rise_star) / (rise_ss - rise_now)
            t = self.time_constant_s * np.log(1.0 / ratio)
        out[heading] = t[heading]
        out[already] = 0.0
        return out


def limit_currents(requested_a, allowed_a) -> tuple[np.ndarray, np.ndarray]:
    """Requested motor currents [A] clipped to +-allowed [A]; also which ones were limited."""
    requested = np.asarray(requested_a, dtype=float)
    allowed = np.asarray(allowed_a, dtype=float)
    if requested.shape != allowed.shape:
        raise ValueError(f"{requested.size} requested currents but {allowed.size} limits")
    if not np.all(np.isfinite(requested)):
        raise ValueError("NaN or Inf current request")
    limited = np.clip(requested, -allowed, allowed)
    return limited, limited != requested
