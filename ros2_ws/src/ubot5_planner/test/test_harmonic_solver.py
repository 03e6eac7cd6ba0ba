"""The production solver: harmonic property, no local minima, precision past float64."""

import math

import numpy as np
import pytest
from ubot5_planner.benchmark_grids import bordered, random_field, serpentine
from ubot5_planner.harmonic_solver import solve_log_potential
from ubot5_planner.occupancy_grid import BORDER, FREE, GOAL, START
from ubot5_planner.sor_reference import solve_sor


def _neighbour_logs(log_phi):
    padded = np.pad(log_phi, 1, constant_values=-np.inf)
    return np.stack([padded[2:, 1:-1], padded[:-2, 1:-1], padded[1:-1, 2:], padded[1:-1, :-2]])


def _mean_value_residual(labels, log_phi):
    """|log(sum of neighbour phi / 4) - log phi| at reachable free cells (0 if harmonic)."""
    nb = _neighbour_logs(log_phi)
    top = nb.max(0)
    cells = (labels == FREE) & np.isfinite(log_phi)
    mean = np.log(np.exp(nb[:, cells] - top[cells]).sum(0) / 4.0) + top[cells]
    return np.abs(mean - log_phi[cells])


def test_one_cell_corridor_matches_the_closed_form_far_below_float64():
    # phi_k = sinh((L + 1 - k) t) / sinh((L + 1) t), cosh t = 2: phi_2000 ~ 1e-1144
    length = 2000
    labels = np.full((3, length + 3), BORDER, dtype=np.uint8)
    labels[1, 1] = GOAL
    labels[1, 2:length + 2] = FREE
    result = solve_log_potential(labels)
    t = math.acosh(2.0)
    k = np.arange(1, length + 1)
    exact = (-k * t + np.log1p(-np.exp(-2 * (length + 1 - k) * t))
             - np.log1p(-np.exp(-2 * (length + 1) * t)))
    got = result.log_phi[1, 2:length + 2]
    assert exact[-1] / math.log(10) < -1000
    assert result.levels > 1  # it had to go past the float64 range
    np.testing.assert_allclose(got, exact, rtol=1e-12)


def test_harmonic_property_on_random_grids():
    for seed in range(5):
        labels = random_field(40, seed)
        result = solve_log_potential(labels)
        residual = _mean_value_residual(labels, result.log_phi)
        assert residual.size > 0
        assert residual.max() < 1e-9, f"seed {seed}: mean-value residual {residual.max()}"


def test_no_local_minima_on_random_grids():
    # every free cell connected to a goal has a neighbour strictly closer (higher phi)
    for seed in range(20):
        labels = random_field(30, 100 + seed, density=0.35)
        result = solve_log_potential(labels)
        better = (_neighbour_logs(result.log_phi) > result.log_phi).any(0)
        cells = result.reachable
        assert better[cells].all(), f"seed {seed}: flat or minimum cell"


def test_unreachable_cells_are_minus_inf_and_flagged():
    labels = bordered(20)
    labels[10, :] = BORDER
    labels[3, 3] = GOAL
    result = solve_log_potential(labels)
    assert result.reachable[5, 5] and not result.reachable[15, 15]
    assert np.isneginf(result.log_phi[15, 15])
    assert result.log_phi[3, 3] == 0.0
    assert np.isneginf(result.log_phi[10, 5])


def test_no_goal_reachable_gives_no_solve():
    labels = bordered(20)
    labels[10, :] = BORDER
    labels[15, 15] = GOAL
    labels[5, 5] = START
    result = solve_log_potential(labels)
    assert not result.reachable[3, 3]
    assert result.levels == 1


def test_start_cell_is_a_high_boundary():
    labels = bordered(15)
    labels[7, 2] = GOAL
    labels[7, 10] = START
    result = solve_log_potential(labels)
    assert np.isneginf(result.log_phi[7, 10])
    assert result.log_phi[7, 9] > result.log_phi[7, 11]


@pytest.mark.parametrize("corridor", [2, 3])
def test_precision_in_a_long_serpentine(corridor):
    labels = serpentine(75, corridor)
    result = solve_log_potential(labels)
    cells = result.reachable
    assert cells.sum() > 2000
    assert np.isfinite(result.log_phi[cells]).all()
    assert result.log_phi[cells].min() / math.log(10) < -300  # below float64's range
    better = (_neighbour_logs(result.log_phi) > result.log_phi).any(0)
    assert better[cells].all()
    assert _mean_value_residual(labels, result.log_phi).max() < 1e-9


def test_reference_sor_agrees_where_it_is_precise_and_goes_flat_where_it_is_not():
    labels = random_field(25, 3, density=0.15)
    ref = solve_sor(labels, tolerance=1e-13, max_iterations=20000)
    assert ref.converged
    result = solve_log_potential(labels)
    cells = result.reachable
    phi_ref = 1.0 - ref.potential[cells]
    phi = np.exp(result.log_phi[cells])
    big = phi > 1e-3
    np.testing.assert_allclose(phi_ref[big], phi[big], rtol=1e-6)
    serp = serpentine(40, 2)
    flat = solve_sor(serp, tolerance=1e-6, max_iterations=20000)
    u = flat.potential
    assert (u[serp == FREE] == 1.0).any()  # the thesis's potential saturates in float64
