"""The careful-exploring overlay (`ubot5_planner/config/careful_exploring.yaml`, the node
graph's parameters) as the in-process maze trial's overrides, so both run the same values.

Node parameters map to the cores' fields by name: the navigator node's `sweep_*` to
ArmSweepConfig (prefix dropped), its others to NavigatorConfig, the compliance node's to
ComplianceConfig, the force estimator node's `contact_on_threshold_n` and the planner node's
`border_localization` and `repeat_growth_m` to TrialSettings.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

PACKAGE = "ubot5_planner"
FILE_NAME = "careful_exploring.yaml"
TIME_LIMIT_S = 3600.0  # the crossings take ~6x the default's (README, "Careful exploring")
SWEEP_PREFIX = "sweep_"
TRIAL_PARAMETERS = {"force_estimator_node": ("contact_on_threshold_n",),
                    "planner_node": ("border_localization", "repeat_growth_m"),
                    "compliance_controller_node": ("contact_sliding_window_s",)}


class ProfileError(ValueError):
    """An overlay that names an unknown node or parameter, or a value the cores refuse."""


def overlay_path() -> Path:
    """The installed overlay (the workspace's share directory)."""
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(PACKAGE)) / "config" / FILE_NAME


def _field_names(config_class) -> set:
    return {f.name for f in fields(config_class)}


def _check(names: set, values: dict, what: str) -> None:
    unknown = sorted(set(values) - names)
    if unknown:
        raise ProfileError(f"{what}: no such field {unknown}")


def overrides_from_overlay(data: dict) -> dict:
    """A parsed overlay ({node: {"ros__parameters": {...}}}) -> {"navigator", "sweep",
    "compliance", "trial_setting"} override dicts, each checked against its core's fields."""
    from ubot5_driver.arm_compliance import ComplianceConfig, ComplianceError
    from ubot5_planner.arm_sweep import ArmSweepConfig, ArmSweepError
    from ubot5_planner.navigator import NavigatorConfig, NavigatorError

    out = {"navigator": {}, "sweep": {}, "compliance": {}, "trial_setting": {}}
    if not isinstance(data, dict):
        raise ProfileError("the overlay must map node names to their parameters")
    for node, section in data.items():
        params = (section or {}).get("ros__parameters", {}) if isinstance(section, dict) else None
        if not isinstance(params, dict):
            raise ProfileError(f"{node}: expected a ros__parameters mapping")
        trial = TRIAL_PARAMETERS.get(node, ())
        out["trial_setting"].update({k: v for k, v in params.items() if k in trial})
        rest = {k: v for k, v in params.items() if k not in trial}
        if node == "navigator_node":
            for name, value in rest.items():
                if name.startswith(SWEEP_PREFIX):
                    out["sweep"][name[len(SWEEP_PREFIX):]] = value
                else:
                    out["navigator"][name] = value
        elif node == "compliance_controller_node":
            out["compliance"].update(rest)
        elif node in TRIAL_PARAMETERS:
            _check(set(), rest, node)
        else:
            raise ProfileError(f"unknown node {node!r} in the overlay")
    _check(_field_names(NavigatorConfig), out["navigator"], "navigator_node")
    _check(_field_names(ArmSweepConfig), out["sweep"], "navigator_node sweep_*")
    _check(_field_names(ComplianceConfig), out["compliance"], "compliance_controller_node")
    try:
        NavigatorConfig(**out["navigator"])
        ArmSweepConfig(**out["sweep"])
        ComplianceConfig(**out["compliance"])
    except (NavigatorError, ArmSweepError, ComplianceError, TypeError) as exc:
        raise ProfileError(str(exc)) from exc
    return out


def load_overrides(path: Path | None = None) -> dict:
    """`overrides_from_overlay` of the overlay file (default: the installed one)."""
    import yaml

    path = Path(path) if path is not None else overlay_path()
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ProfileError(f"{path}: {exc}") from exc
    return overrides_from_overlay(data)
