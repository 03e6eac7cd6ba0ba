"""Random mazes: seeded, corridors wide enough, start at the origin, goal reachable."""

import math

import pytest
from ubot5_sim.maze_file import load_maze_segments
from ubot5_sim.maze_generator import MazeError, distance_to_walls_m, generate_maze
from ubot5_sim.odometry import DiffDriveOdometry, OdometryDrift


def test_same_seed_same_maze_other_seed_other_maze():
    a, b, c = generate_maze(3), generate_maze(3), generate_maze(4)
    assert a.segments == b.segments and a.goal_m == b.goal_m
    assert a.segments != c.segments


@pytest.mark.parametrize("seed", range(8))
def test_geometry(seed):
    maze = generate_maze(seed)
    assert maze.start_m == pytest.approx((0.0, 0.0))
    assert maze.size_m == pytest.approx(5.0)
    assert maze.corridor_width_m >= 0.8
    assert maze.height_m > 0.46  # the end-effectors in the bumper posture
    assert maze.corridor_cells >= 1
    # cell centres keep half a corridor from every wall
    assert distance_to_walls_m(maze, *maze.start_m) >= 0.4
    assert distance_to_walls_m(maze, *maze.goal_m) >= 0.4
    xs = [v for s in maze.segments for v in (s.x0, s.x1)]
    assert max(xs) - min(xs) == pytest.approx(5.0)


def test_narrow_corridors_are_refused():
    with pytest.raises(MazeError):
        generate_maze(0, size_m=5.0, cells=6)


def test_maze_file_round_trip(tmp_path):
    maze = generate_maze(5)
    path = tmp_path / "maze.yaml"
    path.write_text(maze.to_maze_file_text())
    segments = load_maze_segments(path)
    assert len(segments) == len(maze.segments)
    assert segments[0].x0 == pytest.approx(maze.segments[0].x0, abs=1e-6)


def test_odometry_drift_grows_with_distance_and_is_seeded():
    def drive(seed):
        odom = DiffDriveOdometry(0.1, 0.38, drift=OdometryDrift(), seed=seed)
        odom.update(0.0, 0.0, 0.0)
        for k in range(1, 2001):  # 20 m straight, 10 mm steps
            odom.update(k * 0.1, k * 0.1, 0.002)
        return odom.pose

    a, b, c = drive(1), drive(1), drive(2)
    assert (a.x_m, a.y_m) == (b.x_m, b.y_m)
    errors = [math.hypot(p.x_m - 20.0, p.y_m) for p in (a, c)]
    assert all(0.001 < e < 0.8 for e in errors)  # drifts, but not wildly
    exact = DiffDriveOdometry(0.1, 0.38)
    exact.update(0.0, 0.0, 0.0)
    exact.update(200.0, 200.0, 1.0)
    assert exact.pose.x_m == pytest.approx(20.0)
