"""One maze crossed end to end through the full node graph over DDS (issue 6): simulator in
drive mode with the maze's walls, motor interface, force estimator, compliance controller,
planner and navigator nodes, each its own process (experiments/.../maze/dds_crossing.py, the
same runner as `scripts/demo.sh maze`).

The maze is small so that the test stays short on two loaded cores: a 3 m x 3 m room with
one free-standing wall, 0.6 m long, square across the straight line from the start to the
goal (one bump's ellipse covers it). The robot knows only the room's extent and the goal; it
has to feel the wall, put it into the grid and go round one of its ends. It explores at
EXPLORE_SPEED_M_S, twice the navigator's default: most of the crossing is the arc round the
inserted ellipse on new ground, and the test is of the node graph, not of the contact force
(the experiment's metric, scored at the default speed). The simulator runs
in lockstep with the current commands (the closed current loops over DDS keep up however
loaded the machine is), publishing at 250 Hz (the in-process experiment's control rate).
"""

import math
import os

import pytest
from conftest import ROOT
from ubot5_experiments.maze.dds_crossing import CrossingSettings, DdsCrossing, crossing_figure

WALL_X = 0.6  # the wall across the room at x = 0.6 m, from y = -WALL_HALF_M to +WALL_HALF_M
WALL_HALF_M = 0.3
GOAL = (1.3, 0.0)
EXPLORE_SPEED_M_S = 0.09  # [m/s]; the navigator's default: 0.045


def _one_wall_room():
    from ubot5_sim.maze_generator import Maze
    from ubot5_sim.pybullet_world import WallSegment

    x0, y0, x1, y1 = -0.7, -1.5, 2.3, 1.5
    segments = (WallSegment(x0, y0, x1, y0), WallSegment(x1, y0, x1, y1),
                WallSegment(x1, y1, x0, y1), WallSegment(x0, y1, x0, y0),
                WallSegment(WALL_X, -WALL_HALF_M, WALL_X, WALL_HALF_M))
    return Maze(seed=-1, cells=2, pitch_m=1.5, origin_m=(x0, y0), segments=segments,
                start_m=(0.0, 0.0), goal_m=GOAL, start_cell=(0, 1), goal_cell=(1, 1),
                corridor_cells=2, thickness_m=0.05, height_m=0.6)


@pytest.fixture(scope="module")
def crossing():
    maze = _one_wall_room()
    # wall_timeout_s guards against a stalled graph: ~240 s on 2 cores with nothing else
    # running (~390 s at the default explore speed), and a machine with two more busy
    # processes ran out of 480 s 52 s simulated in
    settings = CrossingSettings(real_time_factor=1.0, lockstep_timeout_s=0.05,
                                publish_rate_hz=250.0, time_limit_s=150.0,
                                wall_timeout_s=720.0, grid_cells=45,
                                explore_speed_m_s=EXPLORE_SPEED_M_S,
                                log_dir=ROOT / "results" / "test_logs" / "maze_over_dds")
    lines = []
    result = DdsCrossing(maze, settings, env=dict(os.environ), progress=lines.append).run()
    crossing_figure(result, maze, settings.log_dir / "maze_over_dds.png",
                    f"one-wall room over DDS: {result.state}, {result.bumps} bumps")
    return maze, result, lines


def test_one_wall_room_crossed_through_the_node_graph(crossing):
    maze, result, lines = crossing
    detail = "\n".join(lines[-12:]) + f"\nlogs: {result.logs}"
    assert result.state == "arrived", (f"{result.state}: {result.message}; ended by "
                                       f"{result.ended_by}\n{detail}")
    assert result.success, f"true end {result.final_truth_xy} not at the goal\n{detail}"
    assert result.goal_error_m < 0.3, detail  # the navigator's goal tolerance is 0.15 m
    # It felt the wall (the straight line to the goal runs through it) and went round its end.
    assert result.bumps >= 1, detail
    assert max(abs(y) for _, y in result.truth_path) > WALL_HALF_M, detail
    # the bumps are the compliance controller's deflection contacts, each sensed at a true wall
    # (its point from the walls, by the true base pose; 0.05 m: the estimate's error)
    deflection = [c for c in result.contacts if c["source"] == "deflection"]
    assert deflection, f"{result.contacts}\n{detail}"
    assert not result.false_contacts(sources=("deflection",)), f"{result.contacts}\n{detail}"
    # the wall went into the planner's grid as sensed cells next to x = WALL_X
    from ubot5_planner.occupancy_grid import SENSED

    rows, cols = (result.labels == SENSED).nonzero()
    res = maze.size_m / result.labels.shape[1]
    xs = maze.origin_m[0] + (cols + 0.5) * res
    assert rows.size > 10 and math.isclose(float(xs.mean()), WALL_X, abs_tol=0.45), detail
