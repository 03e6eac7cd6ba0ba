"""Joint torques from measured motor currents with the nominal actuator values (thesis 2.4).

Eq. 2.1, the motor drives the load:        tau = Kt I Rg Rp eta
Eq. 2.2, the load back-drives the motor:   tau = Kt I Rg Rp / eta   (the sensing case at rest)

Per joint an effective gain multiplier from a calibration (the slope of Figure 2.1, see
`gain_calibration`) scales the result; 1.0 = uncalibrated nominal values. A calibration from
stiction-routine breakaway currents can also identify the current-sense scale and the true
efficiency separately (`current_scale`, `efficiency`), which eq. 2.1 and the breakaway load
formula need; without them the gain is taken as a pure current scale at the nominal eta.

ROS-free; SI units; arrays in `joint_names` order.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from ubot5_description.actuators import ActuatorTable

MODES = ("backdriven", "driving", "auto")


class MotorModelError(ValueError):
    """Wrong lengths, NaN/Inf, unknown joints or invalid gains."""


@dataclass(frozen=True)
class BreakawayLoad:
    """Friction-free load torque and static friction recovered from two breakaway currents."""

    load_nm: np.ndarray  # torque the motor must supply to hold the load, friction aside [N m]
    friction_nm: np.ndarray  # static friction at the joint [N m] (>= 0 when consistent)


class MotorModel:
    """Current <-> torque for a set of joints.

    table: the nominal actuator table (`load_actuator_table()`), full or a subset.
    gains: None (all 1.0), a sequence of multipliers in joint order, or a mapping
        joint -> multiplier or joint -> {"gain": g, optional "driving_gain", "current_scale",
        "efficiency"} (the form `gain_calibration.load_gains` returns). Joints not named get 1.0.
    joint_names: the joints (default: the table's), in the order of all arrays.
    rest_velocity_rad_s: below this |velocity| "auto" treats a joint as at rest (eq. 2.2).
    """

    def __init__(self, table: ActuatorTable, gains=None, joint_names=None,
                 rest_velocity_rad_s: float = 0.01):
        names = tuple(joint_names) if joint_names is not None else tuple(table.joint_names)
        try:
            sub = table.subset(names)
        except ValueError as exc:
            raise MotorModelError(str(exc)) from exc
        self.joint_names = names
        self.table = sub
        n = len(names)
        self.torque_per_amp_nm = np.asarray(sub.torque_per_amp_nm, dtype=float).copy()
        self.nominal_efficiency = np.asarray(sub.gearhead_efficiency, dtype=float).copy()
        self.rest_velocity_rad_s = float(rest_velocity_rad_s)
        gain = np.ones(n)
        driving = np.full(n, np.nan)
        scale = np.full(n, np.nan)
        eff = np.full(n, np.nan)
        if gains is None:
            pass
        elif isinstance(gains, Mapping):
            for name, value in gains.items():
                if name not in names:
                    continue  # calibration files may hold the other arm or the wheels
                i = names.index(name)
                if isinstance(value, Mapping):
                    gain[i] = _positive(value.get("gain", 1.0), f"{name}.gain")
                    if value.get("driving_gain") is not None:
                        driving[i] = _positive(value["driving_gain"], f"{name}.driving_gain")
                    if value.get("current_scale") is not None:
                        scale[i] = _positive(value["current_scale"], f"{name}.current_scale")
                    if value.get("efficiency") is not None:
                        eff[i] = _positive(value["efficiency"], f"{name}.efficiency")
                        if eff[i] > 1.0:
                            raise MotorModelError(f"{name}.efficiency {eff[i]} above 1")
                else:
                    gain[i] = _positive(value, f"{name}.gain")
        else:
            values = np.asarray(gains, dtype=float)
            if values.shape != (n,):
                raise MotorModelError(f"gains: expected {n} values, got shape {values.shape}")
            if not np.all(np.isfinite(values) & (values > 0)):
                raise MotorModelError("gains must be finite and > 0")
            gain = values.copy()
        known_split = np.isfinite(scale) & np.isfinite(eff)
        # Without a separate identification the gain acts as a current scale at nominal eta.
        self.efficiency = np.where(np.isfinite(eff), eff, self.nominal_efficiency)
        self.current_scale = np.where(np.isfinite(scale), scale, gain)
        self.gain = gain
        self.driving_gain = np.where(np.isfinite(driving), driving,
                                     np.where(known_split,
                                              self.current_scale * self.efficiency
                                              / self.nominal_efficiency, gain))

    # Validation --------------------------------------------------------------------------
    def _vector(self, values, what: str) -> np.ndarray:
        try:
            array = np.asarray(values, dtype=float)
        except (TypeError, ValueError) as exc:
            raise MotorModelError(f"{what}: not numbers: {values!r}") from exc
        n = len(self.joint_names)
        if array.shape[-1:] != (n,):
            raise MotorModelError(f"{what}: expected {n} values (joints {self.joint_names}), "
                                  f"got shape {array.shape}")
        if not np.all(np.isfinite(array)):
            raise MotorModelError(f"{what}: NaN/Inf rejected")
        return array

    def _backdriven_mask(self, values, velocities_rad_s, mode: str) -> np.ndarray:
        """True where eq. 2.2 applies. `values` are currents or torques (same sign)."""
        if mode not in MODES:
            raise MotorModelError(f"mode must be one of {MODES}, got {mode!r}")
        if mode == "backdriven":
            return np.ones(values.shape, dtype=bool)
        if mode == "driving":
            return np.zeros(values.shape, dtype=bool)
        if velocities_rad_s is None:
            return np.ones(values.shape, dtype=bool)  # at rest: the sensing case
        v = self._vector(velocities_rad_s, "velocities [rad/s]")
        moving = np.abs(v) >= self.rest_velocity_rad_s
        # Power flows from the motor to the load when torque and velocity share a sign.
        driving = moving & (values * v > 0)
        return ~driving

    # Current -> torque -------------------------------------------------------------------
    def joint_torques_nm(self, currents_a, velocities_rad_s=None, mode: str = "backdriven"
                         ) -> np.ndarray:
        """Joint torques [N m] for measured motor currents [A] (arrays over joints, or a 2-D
        array of samples x joints).

        mode "backdriven": eq. 2.2 (at rest, the load holds the motor); "driving": eq. 2.1;
        "auto": eq. 2.1 where the joint moves (|v| >= rest_velocity_rad_s) in the direction of
        the motor torque, eq. 2.2 elsewhere (velocities None = all at rest). Each result is
        scaled by the joint's calibrated gain (driving_gain for eq. 2.1).
        """
        current = self._vector(currents_a, "currents [A]")
        back = self._backdriven_mask(current, velocities_rad_s, mode)
        k = self.torque_per_amp_nm
        eta = self.nominal_efficiency
        return np.where(back, self.gain * k * current / eta,
                        self.driving_gain * k * current * eta)

    # Torque -> current -------------------------------------------------------------------
    def currents_for_torques_a(self, torques_nm, velocities_rad_s=None,
                               mode: str = "driving") -> np.ndarray:
        """Motor currents [A] whose `joint_torques_nm` in the same mode are `torques_nm`.

        Default "driving" (eq. 2.1 inverted): the current that makes the motor apply a torque.
        """
        torque = self._vector(torques_nm, "torques [N m]")
        back = self._backdriven_mask(torque, velocities_rad_s, mode)
        k = self.torque_per_amp_nm
        eta = self.nominal_efficiency
        return np.where(back, torque * eta / (self.gain * k),
                        torque / (self.driving_gain * k * eta))

    # Breakaway (stiction routine) --------------------------------------------------------
    def breakaway_load(self, i_plus_a, i_minus_a) -> BreakawayLoad:
        """Load torque and static friction from the breakaway currents [A] of a joint driven
        positive (`i_plus_a`) and negative (`i_minus_a`) from rest (thesis 3.2).

        With a gearbox of efficiency eta, a breakaway torque tau_b = k s i_b (k = Kt Rg Rp,
        s = current_scale) whose sign agrees with the motion it causes is a driving one
        (eta tau_b = tau_L + d F reaches the load), otherwise a back-driven one
        (tau_b / eta = tau_L + d F), d = +1 / -1 for the direction. So
        tau_L = (e+ + e-) / 2 and F = (e+ - e-) / 2 with e the efficiency-corrected torques;
        for tau_L > F: tau_L = (eta tau_m+ + tau_m- / eta) / 2.
        """
        i_plus = self._vector(i_plus_a, "breakaway currents (+) [A]")
        i_minus = self._vector(i_minus_a, "breakaway currents (-) [A]")
        k = self.torque_per_amp_nm * self.current_scale
        eta = self.efficiency
        tau_plus = k * i_plus
        tau_minus = k * i_minus
        e_plus = np.where(tau_plus > 0, eta * tau_plus, tau_plus / eta)
        e_minus = np.where(tau_minus < 0, eta * tau_minus, tau_minus / eta)
        return BreakawayLoad(load_nm=0.5 * (e_plus + e_minus),
                             friction_nm=0.5 * (e_plus - e_minus))

    def subset(self, joint_names) -> MotorModel:
        """The model restricted to (and reordered as) `joint_names`, gains kept."""
        idx = [self._index(n) for n in joint_names]
        gains = {self.joint_names[i]: {
            "gain": float(self.gain[i]), "driving_gain": float(self.driving_gain[i]),
            "current_scale": float(self.current_scale[i]),
            "efficiency": float(self.efficiency[i])} for i in idx}
        return MotorModel(self.table, gains, joint_names, self.rest_velocity_rad_s)

    def _index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError as exc:
            raise MotorModelError(f"unknown joint '{name}'") from exc


def _positive(value, what: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise MotorModelError(f"{what}: not a number: {value!r}") from exc
    if not (np.isfinite(number) and number > 0):
        raise MotorModelError(f"{what} must be finite and > 0, got {number}")
    return number
