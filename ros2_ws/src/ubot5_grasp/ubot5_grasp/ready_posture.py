"""The arms' ready posture for grasping (config/ready_posture.yaml), ROS-free."""

from __future__ import annotations

from pathlib import Path

import yaml

FILE_NAME = "ready_posture.yaml"


class ReadyPostureError(ValueError):
    """A missing or malformed ready-posture file."""


def default_path() -> Path:
    """The installed file, else the one in the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory("ubot5_grasp")) / "config" / FILE_NAME
        if path.is_file():
            return path
    except (ImportError, LookupError, ValueError):
        pass
    return Path(__file__).resolve().parents[1] / "config" / FILE_NAME


def load_ready_posture(path: Path | str | None = None) -> dict[str, float]:
    """{joint name: position [rad]} of both arms."""
    path = Path(path) if path is not None else default_path()
    try:
        doc = yaml.safe_load(path.read_text())
        posture = {str(k): float(v) for k, v in doc["ready_posture"].items()}
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        raise ReadyPostureError(f"cannot read the ready posture from {path}: {exc}") from exc
    if not posture:
        raise ReadyPostureError(f"{path}: empty ready posture")
    return posture
