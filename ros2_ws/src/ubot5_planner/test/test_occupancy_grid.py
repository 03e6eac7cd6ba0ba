"""The labelled grid: geometry, goals, start, occupancy values."""

import numpy as np
import pytest
from ubot5_planner.occupancy_grid import (
    BORDER,
    GOAL,
    SENSED,
    START,
    GridError,
    GridGeometry,
    OccupancyGrid,
)
from ubot5_planner.planner import HarmonicPlanner


def test_default_is_the_thesis_grid():
    g = GridGeometry()
    assert g.shape == (75, 75)
    assert g.cell_of(-2.5, -2.5) == (0, 0)
    assert g.cell_of(2.49, 2.49) == (74, 74)
    assert g.cell_of(0.0, -2.45) == (0, 37)
    with pytest.raises(GridError):
        g.cell_of(2.6, 0.0)
    with pytest.raises(GridError):
        g.cell_of(float("nan"), 0.0)


def test_bad_geometry_raises():
    for args in [(0.0, 5.0, 0.1), (5.0, 5.0, -0.1), (5.0, 5.0, float("nan")), (0.1, 0.1, 0.1)]:
        with pytest.raises(GridError):
            GridGeometry(*args)


def test_labels_and_occupancy_values():
    grid = OccupancyGrid()
    assert (grid.labels[0] == BORDER).all() and (grid.labels[:, -1] == BORDER).all()
    grid.set_goals([(1.0, 1.0), (-1.0, 1.0)])
    grid.set_start(0.0, -1.0)
    assert (grid.labels == GOAL).sum() == 2 and (grid.labels == START).sum() == 1
    mask = np.zeros(grid.labels.shape, dtype=bool)
    mask[30:40, 30:40] = True
    mask[grid.geometry.cell_of(1.0, 1.0)] = True
    added = grid.add_sensed_obstacle(mask)
    assert added == 100
    assert grid.labels[grid.geometry.cell_of(1.0, 1.0)] == GOAL
    values = grid.occupancy_values()
    assert values.dtype == np.int8
    assert set(np.unique(values)) == {0, 70, 100}
    grid.clear_sensed()
    assert (grid.labels == SENSED).sum() == 0
    grid.set_goals([(2.0, 2.0)])
    assert (grid.labels == GOAL).sum() == 1


def test_goals_on_the_border_or_outside_are_rejected_and_change_nothing():
    grid = OccupancyGrid()
    grid.set_goals([(1.0, 1.0)])
    for goals in ([(2.49, 0.0)], [(3.0, 0.0)], []):
        with pytest.raises(GridError):
            grid.set_goals(goals)
    assert grid.goals_m == [(1.0, 1.0)]


def test_reconfigure_keeps_what_fits():
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 2.0)])
    planner.set_start(-2.0, -2.0)
    planner.insert_obstacle((0.0, 0.0), (1.0, 0.0))
    dropped = planner.configure(GridGeometry(3.0, 3.0, 0.05, -1.5, -1.5))
    assert planner.geometry.shape == (60, 60)
    assert len(dropped) == 2 and not planner.grid.goals_m
    assert (planner.grid.labels == SENSED).sum() == 0
