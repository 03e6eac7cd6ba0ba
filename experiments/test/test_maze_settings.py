"""The maze trial's defaults: the yield bias and the re-arm in both modes, the balancing
navigator options under the explicit settings only."""

import pytest
from ubot5_experiments.maze import careful_profile
from ubot5_experiments.maze.closed_loop import MAZE_COMPLIANCE, TrialSettings, balancing_defaults
from ubot5_experiments.maze_experiment import (
    QUICK_TIME_LIMIT_S,
    TIME_LIMIT_S,
    _extra_args,
    _sweep_overrides,
    _trial_overrides,
    trial_time_limit_s,
)


def test_balancing_defaults_fill_only_what_is_not_set():
    filled = balancing_defaults(TrialSettings(balance=True))
    assert filled.navigator == {"progress_along_heading": True, "backup_turn_gain_per_s": 0.0,
                                "smooth_heading": False}
    assert filled.rearm_detector is True
    explicit = balancing_defaults(TrialSettings(
        balance=True, rearm_detector=False, compliance={"yield_bias_n": 0.0},
        navigator={"progress_along_heading": False, "backup_turn_gain_per_s": 1.5,
                   "explore_speed_m_s": 0.03, "smooth_heading": True}))
    assert explicit.rearm_detector is False
    assert explicit.compliance == {"yield_bias_n": 0.0}
    assert explicit.navigator == {"progress_along_heading": False, "backup_turn_gain_per_s": 1.5,
                                  "explore_speed_m_s": 0.03, "smooth_heading": True}


def test_drive_mode_steers_by_the_smooth_gradient_by_default():
    from ubot5_planner.navigator import NavigatorConfig

    assert NavigatorConfig().smooth_heading is True


def test_drive_stalls_are_attributed_to_an_end_effector_by_default():
    from ubot5_planner.navigator import NavigatorConfig

    assert NavigatorConfig().stall_attribution_n == 0.5


def test_the_maze_runs_the_yield_bias_and_the_re_arm_unless_told_otherwise():
    assert MAZE_COMPLIANCE == {"yield_bias_n": 2.0}
    assert TrialSettings().rearm_detector
    assert not TrialSettings().navigator  # drive mode: no balancing navigator option
    assert _trial_overrides(["rearm_detector=0"]) == {"rearm_detector": False}
    assert _trial_overrides(["rearm_detector=1"]) == {"rearm_detector": True}


def test_sweep_overrides_are_checked_against_the_sweep_config():
    assert _sweep_overrides(["period_s=3", "outer_y_m=0.19"]) == {"period_s": 3.0,
                                                                  "outer_y_m": 0.19}
    with pytest.raises(ValueError, match="--sweep takes"):
        _sweep_overrides(["period=3"])
    with pytest.raises(ValueError, match="inner_y_m must be below"):
        _sweep_overrides(["period_s=3", "inner_y_m=0.2"])


def test_an_explicit_time_limit_wins_over_the_quick_and_careful_ones():
    assert trial_time_limit_s(False, False, None) == TIME_LIMIT_S
    assert trial_time_limit_s(True, True, None) == QUICK_TIME_LIMIT_S
    assert trial_time_limit_s(False, True, None) == careful_profile.TIME_LIMIT_S
    assert trial_time_limit_s(True, True, 7200.0) == 7200.0
    assert _extra_args(["--time-limit", "7200"]).time_limit == 7200.0
    for bad in ("0", "-5", "nan", "inf"):
        with pytest.raises(SystemExit, match="--time-limit"):
            _extra_args(["--time-limit", bad])
