"""Where the robot description files live: the installed share directory, or the source tree."""

from __future__ import annotations

from pathlib import Path

PACKAGE_NAME = "ubot5_description"
URDF_FILE = "ubot5.urdf"
ACTUATORS_FILE = "ubot5_actuators.yaml"


def description_dir() -> Path:
    """Directory holding the URDF and the actuator table.

    The installed share directory when the package is found in the ament index, else the
    repository's `urdf/` (for unit tests run straight from the source tree).
    """
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )

        try:
            return Path(get_package_share_directory(PACKAGE_NAME)) / "urdf"
        except (PackageNotFoundError, OSError):  # OSError: no AMENT_PREFIX_PATH at all
            pass
    except ImportError:
        pass
    return Path(__file__).resolve().parents[1] / "urdf"


def urdf_path() -> Path:
    """Path of the uBot-5 URDF (the single description for PyBullet and Pinocchio)."""
    return description_dir() / URDF_FILE


def actuators_path() -> Path:
    """Path of the nominal actuator and transmission table (YAML)."""
    return description_dir() / ACTUATORS_FILE
