"""Nominal (datasheet) actuator and transmission parameters of the uBot-5 joints.

These are the values the robot's own software may know (hardware model page): motor
torque constants, reductions, the gearhead efficiency eta = 0.70, current ratings and the
motor thermal parameters. The simulator's private deviations from them live in ubot5_sim.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ubot5_description.paths import actuators_path

TRANSMISSIONS = ("gear", "belt", "cable")


class ActuatorTableError(ValueError):
    """The actuator table is missing a joint or holds an invalid value."""


@dataclass(frozen=True)
class ActuatorTable:
    """Per-joint nominal parameters as arrays in `joint_names` order (SI units)."""

    joint_names: tuple[str, ...]
    torque_constant_nm_per_a: np.ndarray
    gearhead_reduction: np.ndarray
    pulley_reduction: np.ndarray
    gearhead_efficiency: np.ndarray
    transmission: tuple[str, ...]
    continuous_current_a: np.ndarray
    hbridge_continuous_current_a: float
    winding_resistance_ohm: np.ndarray
    winding_thermal_resistance_k_per_w: np.ndarray
    winding_thermal_time_constant_s: np.ndarray
    max_winding_temperature_c: np.ndarray
    ambient_temperature_c: float
    current_sense_gain_ua_per_a: float
    current_sense_tolerance_25c: float
    current_sense_tolerance_full_range: float
    sense_resistor_tolerance: float
    adc_lsb_a: float

    @property
    def torque_per_amp_nm(self) -> np.ndarray:
        """Ideal joint torque per motor amp, Kt * Rg * Rp [N m/A], before gearhead losses."""
        return self.torque_constant_nm_per_a * self.gearhead_reduction * self.pulley_reduction

    def index(self, joint_name: str) -> int:
        """Position of a joint in the table's arrays."""
        try:
            return self.joint_names.index(joint_name)
        except ValueError as exc:
            raise ActuatorTableError(f"unknown joint '{joint_name}'") from exc

    def subset(self, joint_names) -> ActuatorTable:
        """The table restricted to (and reordered as) `joint_names`."""
        idx = [self.index(name) for name in joint_names]
        fields = {}
        for name, value in self.__dict__.items():
            if isinstance(value, np.ndarray):
                fields[name] = value[idx]
            elif name in ("joint_names", "transmission"):
                fields[name] = tuple(value[i] for i in idx)
            else:
                fields[name] = value
        return ActuatorTable(**fields)


_PER_JOINT_KEYS = {
    "torque_constant_nm_per_a": "motor_torque_constant_nm_per_a",
    "gearhead_reduction": "gearhead_reduction",
    "pulley_reduction": "pulley_reduction",
    "continuous_current_a": "continuous_current_a",
    "winding_resistance_ohm": "winding_resistance_ohm",
    "winding_thermal_resistance_k_per_w": "winding_thermal_resistance_k_per_w",
    "winding_thermal_time_constant_s": "winding_thermal_time_constant_s",
    "max_winding_temperature_c": "max_winding_temperature_c",
}


def load_actuator_table(path: Path | str | None = None) -> ActuatorTable:
    """Read the actuator table (default: the installed `ubot5_actuators.yaml`)."""
    path = Path(path) if path is not None else actuators_path()
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ActuatorTableError(f"cannot read actuator table {path}: {exc}") from exc
    defaults = data.get("defaults", {})
    joints = data.get("joints") or {}
    if not joints:
        raise ActuatorTableError(f"{path}: no joints")
    names = tuple(joints)
    arrays = {}
    for field, key in _PER_JOINT_KEYS.items():
        values = []
        for name in names:
            if key not in joints[name]:
                raise ActuatorTableError(f"{path}: joint '{name}' has no '{key}'")
            values.append(float(joints[name][key]))
        arrays[field] = np.array(values)
    if np.any(arrays["torque_constant_nm_per_a"] <= 0) or np.any(
            arrays["continuous_current_a"] <= 0):
        raise ActuatorTableError(f"{path}: torque constants and current ratings must be positive")
    efficiency = np.array(
        [float(joints[n].get("gearhead_efficiency", defaults.get("gearhead_efficiency", 0.7)))
         for n in names])
    if np.any((efficiency <= 0) | (efficiency > 1)):
        raise ActuatorTableError(f"{path}: gearhead efficiency must be in (0, 1]")
    transmission = tuple(str(joints[n].get("transmission", "gear")) for n in names)
    bad = [t for t in transmission if t not in TRANSMISSIONS]
    if bad:
        raise ActuatorTableError(f"{path}: unknown transmission kinds {bad}")
    return ActuatorTable(
        joint_names=names,
        gearhead_efficiency=efficiency,
        transmission=transmission,
        hbridge_continuous_current_a=float(defaults.get("hbridge_continuous_current_a", 3.0)),
        ambient_temperature_c=float(defaults.get("ambient_temperature_c", 25.0)),
        current_sense_gain_ua_per_a=float(defaults.get("current_sense_gain_ua_per_a", 377.0)),
        current_sense_tolerance_25c=float(defaults.get("current_sense_tolerance_25c", 0.138)),
        current_sense_tolerance_full_range=float(
            defaults.get("current_sense_tolerance_full_range", 0.205)),
        sense_resistor_tolerance=float(defaults.get("sense_resistor_tolerance", 0.01)),
        adc_lsb_a=float(defaults.get("adc_lsb_a", 0.0016)),
        **arrays,
    )
