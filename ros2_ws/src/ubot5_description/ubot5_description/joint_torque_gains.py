"""The joint torque gains file: a robot's calibration of each joint's current-to-torque gain.

Written by `ubot5_driver.gain_calibration.save_gains` (thesis 2.4.1, Figure 2.1), installed
as ubot5_driver's `config/joint_torque_gains.yaml`, read by the motor interface, the
compliance controller and the force estimator. The format lives here, with the robot's other
description data, so every package reads it without depending on the driver's code:

    joint_torque_gains:
      produced_by: how (tool, robot, date, data)
      nominal_efficiency: 0.7 (informative)
      joints:
        right_arm_tilt_joint: {gain: 1.08, method: figure_2_1_slope, slope: 0.93, ...}
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import yaml

GAINS_FILE = "joint_torque_gains.yaml"
ROOT_KEY = "joint_torque_gains"
INSTALLING_PACKAGE = "ubot5_driver"


class GainsFileError(ValueError):
    """An unreadable or invalid gains file."""


def load_gains(path: Path | str) -> dict[str, dict]:
    """Per-joint entries {joint: {"gain": g, ...}} of a gains file (MotorModel's `gains`)."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise GainsFileError(f"cannot read gains file {path}: {exc}") from exc
    try:
        joints = doc[ROOT_KEY].get("joints") or {}
    except (KeyError, TypeError, AttributeError) as exc:
        raise GainsFileError(f"{path}: no '{ROOT_KEY}' mapping") from exc
    result = {}
    for name, entry in joints.items():
        if not isinstance(entry, dict) or "gain" not in entry:
            raise GainsFileError(f"{path}: joint '{name}' has no gain")
        gain = float(entry["gain"])
        if not (math.isfinite(gain) and gain > 0):
            raise GainsFileError(f"{path}: joint '{name}' gain {gain} must be > 0")
        result[str(name)] = dict(entry)
    return result


def default_gains_path() -> Path | None:
    """The installed `config/joint_torque_gains.yaml` of ubot5_driver, or None (not installed:
    callers fall back to the nominal gains)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory(INSTALLING_PACKAGE)) / "config" / GAINS_FILE
    except (ImportError, LookupError, OSError, ValueError):
        return None
    return path if path.is_file() else None


@dataclass(frozen=True)
class ConfiguredGains:
    """What a node's gains-file parameter gave: the per-joint entries (None: the nominal
    gains, 1.0), where they came from (for the start-up log) and a warning to log, if any."""

    gains: dict[str, dict] | None
    source: str
    warning: str | None = None


def load_configured_gains(path_text: str) -> ConfiguredGains:
    """The gains a node's gains-file parameter names. An explicit path must load: a file asked
    for and missing or invalid raises GainsFileError (the node cannot start). "" takes
    ubot5_driver's installed file, or the nominal gains with a warning when it is not
    installed or unreadable."""
    if path_text:
        return ConfiguredGains(load_gains(path_text), str(path_text))
    path = default_gains_path()
    if path is None:
        return ConfiguredGains(None, "nominal values (gains 1.0)",
                               f"no installed {INSTALLING_PACKAGE} {GAINS_FILE}: nominal gains "
                               "1.0 (eq. 2.1/2.2 with eta 0.70)")
    try:
        return ConfiguredGains(load_gains(path), str(path))
    except GainsFileError as exc:
        return ConfiguredGains(None, "nominal values (gains 1.0)", f"{exc}: nominal gains 1.0")
