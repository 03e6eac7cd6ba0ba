"""Where ubot5_sim's YAML files are: the source tree, else the installed share directory."""

from __future__ import annotations

from pathlib import Path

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
