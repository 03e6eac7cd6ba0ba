"""The production solver: harmonic property, no local minima, precision past float64."""

import math

import numpy as np
import pytest
from ubot5_planner.benchmark_grids import bordered, random_field, serpentine
from ubot5_planner.harmonic_solver import FactorCache, solve_log_potential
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


def test_windowed_levels_match_the_closed_form_in_a_very_long_corridor():
    length = 7000  # phi_7000 ~ 1e-4000: many levels, each solving a window of the corridor
    labels = np.full((3, length + 3), BORDER, dtype=np.uint8)
    labels[1, 1] = GOAL
    labels[1, 2:length + 2] = FREE
    result = solve_log_potential(labels)
    assert result.levels > 5
    t = math.acosh(2.0)
    k = np.arange(1, length + 1)
    exact = (-k * t + np.log1p(-np.exp(-2 * (length + 1 - k) * t))
             - np.log1p(-np.exp(-2 * (length + 1) * t)))
    np.testing.assert_allclose(result.log_phi[1, 2:length + 2], exact, rtol=1e-12)


def test_windowed_levels_agree_with_whole_region_levels(monkeypatch):
    import ubot5_planner.harmonic_solver as solver

    labels = serpentine(150, 3)
    windowed = solve_log_potential(labels)
    monkeypatch.setattr(solver, "WINDOW_CELLS", 10**9)
    whole = solve_log_potential(labels)
    cells = whole.reachable
    assert windowed.levels > 2
    np.testing.assert_allclose(windowed.log_phi[cells], whole.log_phi[cells], rtol=1e-12)


@pytest.mark.parametrize("corridor", [3, 5])
def test_reused_factor_after_bumps_equals_a_fresh_solve(corridor):
    """Re-solves that keep the cached factor's valid rows give the fresh solve's log phi,
    cell by cell, also in a deep serpentine (phi ~ 1e-450) and for changes near the end,
    the start and the middle of the elimination order."""
    rng = np.random.default_rng(corridor)
    labels = serpentine(75, corridor)
    cache = FactorCache()
    solve_log_potential(labels, cache)
    fractions = []
    for row in (70, 40, 3, 55, 20):
        while (labels[row] == FREE).sum() < 20:  # a corridor row, not a wall
            row += 1
        col = int(rng.integers(20, 55))
        labels[row, col:col + 5] = START  # a high boundary, not closing the corridor
        reused = solve_log_potential(labels, cache)
        fractions.append(cache.last_refactored_fraction)
        fresh = solve_log_potential(labels)
        assert np.array_equal(np.isfinite(reused.log_phi), np.isfinite(fresh.log_phi))
        ok = np.isfinite(fresh.log_phi)
        np.testing.assert_allclose(reused.log_phi[ok], fresh.log_phi[ok], rtol=0, atol=1e-10)
    assert min(fractions) < 0.2  # a change late in the order re-factored little
    assert fresh.log10_phi()[ok].min() < -200
    solve_log_potential(labels, cache)
    assert cache.last_refactored_fraction == 0.0  # nothing changed: nothing re-factored
