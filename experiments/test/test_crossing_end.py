"""What ends a crossing over DDS, and the demo's limits (no node graph started)."""

import pytest
from ubot5_experiments.maze.dds_crossing import CrossingSettings, crossing_end
from ubot5_experiments.maze.demo import main as demo_main

SETTINGS = CrossingSettings(time_limit_s=3600.0, wall_timeout_s=1800.0)


def test_a_crossing_goes_on_until_a_final_state_or_a_limit():
    assert crossing_end(None, 0.0, 10.0, 20.0, SETTINGS) == ""
    assert crossing_end("driving", 5.0, 465.0, 1799.0, SETTINGS) == ""
    assert crossing_end("arrived", 0.0, 465.0, 100.0, SETTINGS) == ""  # not yet settled
    assert crossing_end("arrived", 0.2, 465.0, 100.0, SETTINGS) == "the navigator (arrived)"


def test_the_limit_that_ended_it_is_named():
    assert crossing_end("driving", 5.0, 3600.0, 100.0, SETTINGS) == (
        "the time limit (3600 s simulated)")
    # the careful demo of maze 6 before the demo's wall timeout followed its time limit
    assert crossing_end("driving", 5.0, 465.2, 1801.0, SETTINGS) == (
        "the wall timeout (1800 s wall, at 0.26 of real time)")
    assert crossing_end("arrived", 0.2, 3600.0, 1801.0, SETTINGS) == "the navigator (arrived)"


@pytest.mark.parametrize("flag", ["--wall-timeout", "--time-limit"])
@pytest.mark.parametrize("value", ["0", "-3", "nan", "inf"])
def test_the_demo_refuses_a_limit_that_is_not_a_positive_time(flag, value, capsys):
    with pytest.raises(SystemExit):
        demo_main([flag, value])
    assert f"{flag} takes a number of seconds > 0" in capsys.readouterr().err
