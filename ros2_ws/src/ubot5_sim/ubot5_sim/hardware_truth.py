"""The simulator's private truth about one robot: how its hardware deviates from the datasheet.

Per-channel current-sense gain errors, offsets, noise and thermal drift, the true transmission
efficiencies and the joint friction, drawn from a seed within the ranges of
`config/hardware_truth.yaml`. Only the simulator may read a `HardwareTruth`; the robot's
software knows the nominal `ActuatorTable` and whatever it calibrates itself.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from ubot5_description.actuators import ActuatorTable
from ubot5_description.joint_kinds import joint_kind

from ubot5_sim.config_files import read_config_mapping

CONFIG_FILE = "hardware_truth.yaml"


class HardwareTruthError(ValueError):
    """The hardware-truth configuration is missing a value or holds an invalid one."""


def load_truth_config(path: Path | str | None = None) -> dict:
    """Read the hardware-truth ranges (default: `config/hardware_truth.yaml` of ubot5_sim)."""
    try:
        return read_config_mapping(CONFIG_FILE, path, "hardware truth config")
    except ValueError as exc:
        raise HardwareTruthError(str(exc)) from exc


@dataclass(frozen=True)
class HardwareTruth:
    """One robot's true hardware, arrays in the actuator table's `joint_names` order.

    A current-sense channel reads
    `sense_gain_factor * (1 + drift) * I + sense_offset_a + noise`, where the drift fraction
    follows a first-order heating state driven by I^2 (see `CurrentSenseBank`).
    """

    joint_names: tuple[str, ...]
    seed: int
    sense_gain_factor: np.ndarray  # true reading / true current at 25 C = 1 + channel error [-]
    sense_offset_a: np.ndarray  # zero offset of a reading [A]
    sense_noise_std_a: np.ndarray  # RMS of the Gaussian reading noise [A]
    sense_drift_time_constant_s: np.ndarray  # heating time constant [s]
    sense_drift_fraction_per_a2: np.ndarray  # settled gain increase per A^2 of current [1/A^2]
    sense_drift_max_fraction: np.ndarray  # cap on the gain increase (full-range tolerance) [-]
    efficiency_true: np.ndarray  # gearhead + transmission efficiency, both directions [-]
    stiction_nm: np.ndarray  # static friction torque at the joint [N m]
    coulomb_nm: np.ndarray  # kinetic friction torque at the joint [N m]
    viscous_nm_s_per_rad: np.ndarray  # viscous friction coefficient [N m s/rad]

    def __post_init__(self) -> None:
        for field in fields(self):
            value = getattr(self, field.name)
            if isinstance(value, np.ndarray):
                if value.shape != (len(self.joint_names),):
                    raise HardwareTruthError(
                        f"{field.name}: shape {value.shape}, expected ({len(self.joint_names)},)")
                value.flags.writeable = False

    def subset(self, joint_names) -> HardwareTruth:
        """The truth restricted to (and reordered as) `joint_names`."""
        try:
            idx = [self.joint_names.index(name) for name in joint_names]
        except ValueError as exc:
            raise HardwareTruthError(f"unknown joint in {list(joint_names)}") from exc
        values = {}
        for field in fields(self):
            value = getattr(self, field.name)
            if isinstance(value, np.ndarray):
                values[field.name] = value[idx].copy()
            elif field.name == "joint_names":
                values[field.name] = tuple(joint_names)
            else:
                values[field.name] = value
        return HardwareTruth(**values)


def _section(config: dict, *keys: str):
    value = config
    for depth, key in enumerate(keys):
        if not isinstance(value, dict) or key not in value:
            raise HardwareTruthError(f"hardware truth config has no '{'.'.join(keys[:depth + 1])}'")
        value = value[key]
    return value


def _range(config: dict, *keys: str) -> tuple[float, float]:
    value = _section(config, *keys)
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise HardwareTruthError(f"{'.'.join(keys)}: expected [low, high], got {value!r}") from exc
    if not (np.isfinite(low) and np.isfinite(high) and low <= high):
        raise HardwareTruthError(f"{'.'.join(keys)}: invalid range [{low}, {high}]")
    return low, high


def _draw(rng: np.random.Generator, ranges: list[tuple[float, float]]) -> np.ndarray:
    low, high = np.array(ranges).T
    return rng.uniform(low, high)


def draw_hardware_truth(seed: int, table: ActuatorTable, config: dict | None = None
                        ) -> HardwareTruth:
    """Draw one robot's hardware truth from `seed` (same seed, same robot) for `table`'s joints.

    Gain errors lie within +-(tolerance at 25 C) * (1 + sense-resistor tolerance) of the
    table; the drift is capped so that the gain including drift stays within the table's
    full-range tolerance.
    """
    config = load_truth_config() if config is None else config
    rng = np.random.default_rng(seed)
    n = len(table.joint_names)
    sense = _section(config, "current_sense")
    friction = _section(config, "friction")
    kinds = _section(friction, "kinds")
    joint_kinds = [_kind_of(name, kinds) for name in table.joint_names]

    error_bound = table.current_sense_tolerance_25c * (1.0 + table.sense_resistor_tolerance)
    gain = 1.0 + rng.uniform(-error_bound, error_bound, n)
    offset_a = rng.uniform(*_range(sense, "offset_a"), n)
    noise_std_a = rng.uniform(*_range(sense, "noise_std_a"), n)
    if np.any(noise_std_a < 0):
        raise HardwareTruthError("current_sense.noise_std_a must be >= 0")

    time_constant_s = rng.uniform(*_range(sense, "thermal_drift", "time_constant_s"), n)
    rise_a = rng.uniform(*_range(sense, "thermal_drift", "rise_at_reference_a"), n)
    reference_a = float(_section(sense, "thermal_drift", "reference_current_a"))
    if np.any(time_constant_s <= 0) or np.any(rise_a < 0) or not reference_a > 0:
        raise HardwareTruthError("thermal drift: time constants and reference current must be "
                                 "> 0, rises >= 0")
    # Settled extra reading at the reference current = gain * fraction * I_ref = rise.
    drift_per_a2 = rise_a / (gain * reference_a**3)
    drift_max = (1.0 + table.current_sense_tolerance_full_range) / gain - 1.0

    efficiency = _draw(rng, [_range(config, "efficiency", kind) for kind in table.transmission])
    if np.any((efficiency <= 0) | (efficiency > 1)):
        raise HardwareTruthError("efficiency ranges must lie within (0, 1]")

    stiction_nm = _draw(rng, [_range(kinds, kind, "stiction_nm") for kind in joint_kinds])
    coulomb_fraction = rng.uniform(*_range(friction, "coulomb_fraction_of_stiction"), n)
    viscous = _draw(rng, [_range(kinds, kind, "viscous_nm_s_per_rad") for kind in joint_kinds])
    if np.any(stiction_nm < 0) or np.any(viscous < 0) or np.any(
            (coulomb_fraction < 0) | (coulomb_fraction > 1)):
        raise HardwareTruthError("friction: torques and coefficients must be >= 0, the Coulomb "
                                 "fraction within [0, 1]")

    return HardwareTruth(
        joint_names=tuple(table.joint_names),
        seed=int(seed),
        sense_gain_factor=gain,
        sense_offset_a=offset_a,
        sense_noise_std_a=noise_std_a,
        sense_drift_time_constant_s=time_constant_s,
        sense_drift_fraction_per_a2=drift_per_a2,
        sense_drift_max_fraction=drift_max,
        efficiency_true=efficiency,
        stiction_nm=stiction_nm,
        coulomb_nm=coulomb_fraction * stiction_nm,
        viscous_nm_s_per_rad=viscous,
    )



def _kind_of(joint_name: str, kinds) -> str:
    try:
        return joint_kind(joint_name, kinds)
    except ValueError as exc:
        raise HardwareTruthError(str(exc)) from exc
