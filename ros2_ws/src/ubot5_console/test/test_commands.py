"""Commands from the page: accepted shapes and the clear rejections."""

import math

import pytest
from ubot5_console import commands as cmd
from ubot5_console.commands import CommandError, parse_command


def test_accepted_commands():
    assert parse_command({"id": 7, "cmd": "add_goal", "x_m": 1, "y_m": -2.5}) == \
        ("7", cmd.AddGoal(1.0, -2.5))
    assert parse_command({"cmd": "set_goals", "goals": [[0, 1], [2, 3]]})[1] == \
        cmd.SetGoals(((0.0, 1.0), (2.0, 3.0)))
    assert parse_command({"cmd": "set_start", "x_m": 0.5, "y_m": 0.25})[1] == \
        cmd.SetStart(0.5, 0.25)
    grid = parse_command({"cmd": "configure_grid", "size_x_m": 5, "size_y_m": 4,
                          "resolution_m": 0.05})[1]
    assert grid == cmd.ConfigureGrid(5.0, 4.0, 0.05, 0.0, 0.0)
    assert parse_command({"cmd": "run"})[1] == cmd.NavigatorStart()
    assert parse_command({"cmd": "stop"})[1] == cmd.NavigatorStop()
    assert parse_command({"cmd": "tare", "arm": "left"})[1] == cmd.Tare("left")
    grasp = parse_command({"cmd": "grasp_start", "use_object_center": True,
                           "object_center": [0.3, 0, 0.5], "max_probes": 12})[1]
    assert grasp.use_object_center and grasp.object_center == (0.3, 0.0, 0.5)
    assert grasp.max_probes == 12 and grasp.squeeze_force_n == 0.0


@pytest.mark.parametrize("obj, match", [
    ([], "JSON object"),
    ({"cmd": "fly"}, "unknown command"),
    ({"cmd": "add_goal", "x_m": 1}, "'y_m' is missing"),
    ({"cmd": "add_goal", "x_m": math.nan, "y_m": 0}, "finite"),
    ({"cmd": "add_goal", "x_m": "1", "y_m": 0}, "must be a number"),
    ({"cmd": "add_goal", "x_m": True, "y_m": 0}, "must be a number"),
    ({"cmd": "set_goals", "goals": []}, "non-empty"),
    ({"cmd": "set_goals", "goals": [[1, 2, 3]]}, r"\[x, y\]"),
    ({"cmd": "set_goals", "goals": [[0, 0]] * 65}, "at most 64"),
    ({"cmd": "configure_grid", "size_x_m": 5, "size_y_m": 5, "resolution_m": 0.001},
     "cells"),
    ({"cmd": "configure_grid", "size_x_m": 1, "size_y_m": 1, "resolution_m": 2},
     "larger than the grid"),
    ({"cmd": "configure_grid", "size_x_m": -1, "size_y_m": 5, "resolution_m": 0.1},
     "outside"),
    ({"cmd": "tare", "arm": "middle"}, "'arm'"),
    ({"cmd": "grasp_start", "max_probes": 2.5}, "integer"),
    ({"cmd": "grasp_start", "object_center": [1, 2]}, r"\[x, y, z\]"),
    ({"cmd": "run", "id": [1]}, "'id'"),
])
def test_rejected_commands(obj, match):
    with pytest.raises(CommandError, match=match):
        parse_command(obj)
