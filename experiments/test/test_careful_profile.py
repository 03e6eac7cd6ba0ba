"""The careful-exploring overlay: what the in-process maze takes from it, that every parameter
in it is one its node declares in its own config, and the errors for a bad overlay."""

from pathlib import Path

import pytest
import yaml
from ubot5_experiments.maze import careful_profile
from ubot5_experiments.maze.careful_profile import ProfileError, overrides_from_overlay
from ubot5_experiments.maze_experiment import _extra_args
from ubot5_planner.arm_sweep import ArmSweepConfig

SRC = Path(__file__).resolve().parents[2] / "ros2_ws" / "src"
OVERLAY = SRC / "ubot5_planner" / "config" / careful_profile.FILE_NAME
NODE_PACKAGES = {"navigator_node": "ubot5_planner", "compliance_controller_node": "ubot5_driver",
                 "force_estimator_node": "ubot5_force", "planner_node": "ubot5_planner"}


def _overlay() -> dict:
    return yaml.safe_load(OVERLAY.read_text())


def test_the_overlay_turns_the_sweep_on_and_slows_exploring():
    out = careful_profile.load_overrides(OVERLAY)
    assert ArmSweepConfig(**out["sweep"]).enabled
    assert out["navigator"]["explore_speed_m_s"] < 0.045  # the default's exploring speed
    # the side guard with the slide test (a guard alone took a wall ahead's friction for a
    # side push)
    assert out["navigator"]["side_touch_force_n"] > 0
    assert out["navigator"]["side_touch_slide_window_s"] > 0
    assert set(out["compliance"]) == {"null_space_stiffness_nm_per_rad"}
    assert set(out["trial_setting"]) == {"contact_on_threshold_n", "border_localization",
                                         "contact_sliding_window_s"}
    assert out["trial_setting"]["border_localization"] is True


def test_every_overlay_parameter_is_in_its_nodes_own_config():
    for node, section in _overlay().items():
        config = SRC / NODE_PACKAGES[node] / "config" / f"{node}.yaml"
        declared = yaml.safe_load(config.read_text())[node]["ros__parameters"]
        assert set(section["ros__parameters"]) <= set(declared), node


def test_the_installed_overlay_is_the_source_one():
    pytest.importorskip("ament_index_python")
    try:
        installed = careful_profile.overlay_path()
    except LookupError:
        pytest.skip("ubot5_planner is not built")
    assert installed.read_text() == OVERLAY.read_text()


def test_explicit_overrides_win_over_the_overlay():
    args = _extra_args(["--careful", "--navigator", "explore_speed_m_s=0.01"])
    assert args.navigator["explore_speed_m_s"] == 0.01
    assert args.sweep == careful_profile.load_overrides()["sweep"]


@pytest.mark.parametrize("data", [
    {"planner_node": {"ros__parameters": {"grid_cells": 75}}},
    {"navigator_node": {"ros__parameters": {"no_such_speed": 1.0}}},
    {"navigator_node": {"ros__parameters": {"sweep_no_such_y_m": 1.0}}},
    {"force_estimator_node": {"ros__parameters": {"base_frame": "base_link"}}},
    {"navigator_node": {"ros__parameters": {"sweep_period_s": -1.0}}},
    {"compliance_controller_node": {"ros__parameters": {"null_space_stiffness_nm_per_rad": -1}}},
    {"navigator_node": ["explore_speed_m_s"]},
    ["navigator_node"],
])
def test_a_bad_overlay_raises_a_profile_error(data):
    with pytest.raises(ProfileError):
        overrides_from_overlay(data)
