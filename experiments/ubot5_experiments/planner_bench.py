"""The planner's solvers side by side (issue 6): the thesis's SOR (omega 1.9, absolute
tolerance), a log-space Gauss-Seidel relaxation after Wray et al. (IROS 2016; stops when no
log value changes by 1e-9; its largest relative error in phi against the exact solution is
reported) and the production exact log-space solver, on open rooms and serpentine mazes of
75 x 75, 150 x 150 and 300 x 300 cells, and the 75 x 75 re-solve after one bump.

Per case: `reference_ms`, `solver_ms`, and whether each leaves a usable descent direction at
every free cell connected to the goal (`reference_ok`, `solver_ok`: some 4-neighbour strictly
lower in u, i.e. strictly higher in phi = 1 - u), plus the deepest potential (log10 phi) and
the solver's mean-value residual (log units; 0 = exactly harmonic). The reference's iteration
count is capped (`--quick`: lower caps); `reference_converged` says whether it met its
tolerance. Times are CPU times of this process (`*_wall_ms`: wall clock).
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress

NAME = "planner_bench"
DESCRIPTION = "harmonic planner: thesis SOR vs the exact log-space solver, 75/150/300 grids"

SOR_TOLERANCE = 1e-6
LOG_SPACE_TOLERANCE = 1e-9
LOG_SPACE_CAP = {75: 20000, 150: 6000, 300: 1000}
QUICK_LOG_SPACE_CAP = {75: 2000, 150: 500, 300: 100}
SOR_CAP = {75: 20000, 150: 20000, 300: 8000}
QUICK_SOR_CAP = {75: 3000, 150: 1000, 300: 300}
BUMP_TRIALS = 40


def _cases(sizes):
    from ubot5_planner.benchmark_grids import bordered, serpentine
    from ubot5_planner.occupancy_grid import GOAL

    for n in sizes:
        open_room = bordered(n)
        open_room[n - 3, 2] = GOAL
        yield f"open {n}", n, open_room
        yield f"serpentine {n} (corridors {max(3, n // 15)} cells)", n, serpentine(
            n, max(3, n // 15))
        yield f"serpentine {n} (corridors 3 cells)", n, serpentine(n, 3)


def _neighbours(values, fill):
    padded = np.pad(values, 1, constant_values=fill)
    return np.stack([padded[2:, 1:-1], padded[:-2, 1:-1], padded[1:-1, 2:], padded[1:-1, :-2]])


def _descent_everywhere(labels, reachable, values, higher_is_better: bool) -> bool:
    fill = -np.inf if higher_is_better else np.inf
    nb = _neighbours(values, fill)
    better = (nb > values).any(0) if higher_is_better else (nb < values).any(0)
    return bool(better[reachable].all())


def _residual(labels, log_phi) -> float:
    from ubot5_planner.occupancy_grid import FREE

    nb = _neighbours(log_phi, -np.inf)
    top = nb.max(0)
    cells = (labels == FREE) & np.isfinite(log_phi)
    mean = np.log(np.exp(nb[:, cells] - top[cells]).sum(0) / 4.0) + top[cells]
    return float(np.abs(mean - log_phi[cells]).max())


def _time(fn, repeats: int):
    """Median CPU time [ms] (the process's own time: the machine is shared, wall time counts
    other processes), median wall time [ms], and the last result."""
    cpu, wall, out = [], [], None
    for _ in range(repeats):
        start_cpu, start_wall = time.process_time(), time.perf_counter()
        out = fn()
        cpu.append(time.process_time() - start_cpu)
        wall.append(time.perf_counter() - start_wall)
    return statistics.median(cpu) * 1e3, statistics.median(wall) * 1e3, out


def _bump_resolve(seed: int, trials: int, progress: Progress) -> dict:
    """Median time of one re-solve of the 75 x 75 thesis grid after a bump, bumps at random
    wall-like spots, accumulating."""
    from ubot5_planner.planner import HarmonicPlanner

    rng = np.random.default_rng(seed)
    planner = HarmonicPlanner()
    planner.set_goals([(-2.0, 2.0)])
    planner.set_start(2.0, -2.0)
    planner.field()
    cpu, wall = [], []
    for k in range(trials):
        angle = rng.uniform(0, 2 * math.pi)
        point = rng.uniform(-1.8, 1.8, size=2)
        planner.insert_obstacle(point, (math.cos(angle), math.sin(angle)))
        start_cpu, start_wall = time.process_time(), time.perf_counter()
        planner.field()
        cpu.append(time.process_time() - start_cpu)
        wall.append(time.perf_counter() - start_wall)
        progress.update("75 x 75 re-solve after a bump", k + 1, trials)
    return {"resolve_after_bump_75_median_ms": statistics.median(cpu) * 1e3,
            "resolve_after_bump_75_p90_ms": float(np.percentile(cpu, 90)) * 1e3,
            "resolve_after_bump_75_median_wall_ms": statistics.median(wall) * 1e3,
            "resolve_after_bump_75_trials": trials}


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    from ubot5_planner.harmonic_solver import solve_log_potential
    from ubot5_planner.log_space_reference import solve_log_space
    from ubot5_planner.sor_reference import solve_sor

    caps = QUICK_SOR_CAP if options.quick else SOR_CAP
    log_caps = QUICK_LOG_SPACE_CAP if options.quick else LOG_SPACE_CAP
    sizes = (75, 150) if options.quick else (75, 150, 300)
    cases = list(_cases(sizes))
    metrics = {"cases": {}}
    rows = []
    for k, (name, n, labels) in enumerate(cases):
        progress.update("cases", k, len(cases), name)
        repeats = 5 if n <= 150 else 3
        solver_ms, solver_wall_ms, potential = _time(
            lambda labels=labels: solve_log_potential(labels), repeats)
        reference_ms, reference_wall_ms, ref = _time(lambda labels=labels, n=n: solve_sor(
            labels, omega=1.9, tolerance=SOR_TOLERANCE, max_iterations=caps[n]), 1)
        log_ms, log_wall_ms, log_ref = _time(lambda labels=labels, n=n: solve_log_space(
            labels, tolerance=LOG_SPACE_TOLERANCE, max_sweeps=log_caps[n]), 1)
        reachable = potential.reachable
        log_error = np.abs(log_ref.log_phi[reachable] - potential.log_phi[reachable])
        log_ok = _descent_everywhere(labels, reachable, log_ref.log_phi, True)
        solver_ok = _descent_everywhere(labels, reachable, potential.log_phi, True)
        reference_ok = _descent_everywhere(labels, reachable, ref.potential, False)
        deepest = float(potential.log_phi[reachable].min() / math.log(10))
        case = {"cells": n * n, "free_connected": int(reachable.sum()),
                "reference_ms": reference_ms, "reference_iterations": ref.iterations,
                "reference_converged": ref.converged, "reference_ok": reference_ok,
                "reference_flat_cells": int(((1.0 - ref.potential[reachable]) <= 0).sum()),
                "reference_wall_ms": reference_wall_ms, "solver_wall_ms": solver_wall_ms,
                "log_space_ms": log_ms, "log_space_sweeps": log_ref.sweeps,
                "log_space_converged": log_ref.converged, "log_space_ok": log_ok,
                "log_space_max_relative_error": float(np.expm1(log_error.max()))
                if np.isfinite(log_error).all() else float("inf"),
                "solver_ms": solver_ms, "solver_ok": solver_ok, "solver_levels": potential.levels,
                "deepest_log10_phi": deepest,
                "solver_mean_value_residual": _residual(labels, potential.log_phi)}
        metrics["cases"][name] = case
        rows.append((name, f"{reference_ms:.0f}", ref.iterations, reference_ok,
                     f"{log_ms:.0f}", log_ref.sweeps, log_ok,
                     f"{case['log_space_max_relative_error']:.1e}",
                     f"{solver_ms:.1f}", solver_ok, potential.levels, f"{deepest:.0f}"))
    progress.update("cases", len(cases), len(cases))
    metrics.update(_bump_resolve(options.seed, 10 if options.quick else BUMP_TRIALS, progress))
    metrics["solver_ok_all"] = all(c["solver_ok"] for c in metrics["cases"].values())
    metrics["solver_300_max_ms"] = max(
        (c["solver_ms"] for name, c in metrics["cases"].items() if " 300" in name),
        default=float("nan"))
    metrics["solver_300_realistic_max_ms"] = max(
        (c["solver_ms"] for name, c in metrics["cases"].items()
         if " 300" in name and "3 cells" not in name), default=float("nan"))
    notes = [f"75 x 75 re-solve after one bump: median "
             f"{metrics['resolve_after_bump_75_median_ms']:.1f} ms (target <= 5 ms), p90 "
             f"{metrics['resolve_after_bump_75_p90_ms']:.1f} ms",
             f"solver_ok on every case: {metrics['solver_ok_all']}",
             "Times (*_ms) are the process's CPU time (median of repeats); *_wall_ms in the "
             "JSON. Run with OPENBLAS_NUM_THREADS=1 on a shared machine: threaded BLAS in the "
             "banded Cholesky only adds contention."]
    return ExperimentResult(
        metrics=metrics,
        table_header=("case", "reference_ms", "SOR iterations", "reference_ok",
                      "log-space GS ms", "sweeps", "log-space ok", "log-space phi error",
                      "solver_ms", "solver_ok", "solver levels", "deepest log10 phi"),
        table_rows=rows, notes=notes)
