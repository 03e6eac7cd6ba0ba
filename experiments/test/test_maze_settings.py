"""The balancing maze trial's defaults: under the explicit settings, never in drive mode."""

from ubot5_experiments.maze.closed_loop import TrialSettings, balancing_defaults
from ubot5_experiments.maze_experiment import _trial_overrides


def test_balancing_defaults_fill_only_what_is_not_set():
    filled = balancing_defaults(TrialSettings(balance=True))
    assert filled.navigator == {"progress_along_heading": True}
    assert filled.compliance == {"yield_bias_n": 2.0}
    assert filled.rearm_detector is True
    explicit = balancing_defaults(TrialSettings(
        balance=True, rearm_detector=False, compliance={"yield_bias_n": 0.0},
        navigator={"progress_along_heading": False, "explore_speed_m_s": 0.03}))
    assert explicit.rearm_detector is False
    assert explicit.compliance == {"yield_bias_n": 0.0}
    assert explicit.navigator == {"progress_along_heading": False, "explore_speed_m_s": 0.03}


def test_drive_mode_keeps_the_detector_re_arm_off_and_takes_it_from_the_command_line():
    assert not TrialSettings().rearm_detector
    assert _trial_overrides(["rearm_detector=0"]) == {"rearm_detector": False}
    assert _trial_overrides(["rearm_detector=1"]) == {"rearm_detector": True}
