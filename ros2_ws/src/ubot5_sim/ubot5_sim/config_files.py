"""ubot5_sim's YAML files: found in the source tree, else the installed share directory."""

from __future__ import annotations

from pathlib import Path

import yaml

PACKAGE_NAME = "ubot5_sim"


def config_file_path(filename: str) -> Path:
    """Path of `config/<filename>`; raises FileNotFoundError naming both places looked at."""
    source = Path(__file__).resolve().parents[1] / "config" / filename
    if source.is_file():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory

        installed = Path(get_package_share_directory(PACKAGE_NAME)) / "config" / filename
    except (ImportError, LookupError, OSError, ValueError) as exc:
        raise FileNotFoundError(
            f"cannot find {filename}: not at {source} and no installed {PACKAGE_NAME}") from exc
    if not installed.is_file():
        raise FileNotFoundError(f"cannot find {filename}: not at {source} nor {installed}")
    return installed


def read_config_mapping(filename: str, path: Path | str | None, what: str) -> dict:
    """The mapping in `path` (default: `config/<filename>`) [raises ValueError naming `what`]."""
    try:
        path = Path(path) if path is not None else config_file_path(filename)
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"cannot read {what} {path}: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping at the top level")
    return data
