"""Crossing unknown mazes by touch (thesis chapter 5, issue 6): K random 5 m x 5 m mazes,
each crossed in-process (maze/closed_loop.py: simulator core in drive mode, the compliance,
contact-detection, planner and navigator cores in lockstep; the software sees only
encoders, currents and odometry).

Metrics: trials, successes, success_rate, median_path_ratio (true driven path / shortest
path of the robot's centre in the true map), body_collisions (contacts of the walls with any
robot link but the end-effectors, counted per contact episode), mean_peak_contact_force_n
(per trial the largest true normal force between one end-effector and the walls at any physics
step, unfiltered, as the compliance issue scores impacts; the mean over trials; its 10 ms
average beside it as mean_peak_contact_force_10ms_n),
median_time_s; plus bumps, odometry errors and planner solve times. A PNG like Figure 5.3
per trial and an animated GIF of the first one in the plots directory.
Targets over 20 mazes: success >= 95 %, median path ratio <= 2.0, 0 body collisions, mean
peak contact force <= 10 N. `--jobs` up to 2 (processes); maze seeds are
1000 * seed + trial.

`--balance`: the same mazes with the robot balancing on its two wheels (the balance
controller core tracks the navigator's twist; issue 8); adds `falls` (a fall ends the trial)
and `leaning_on_a_wall` (trials ended because the controller reported the robot leaning on
a wall for 10 s: it cannot get up by itself). Balancing adds to the maze's defaults
(yield_bias_n=2, rearm_detector=1) `progress_along_heading=1` and
`backup_turn_gain_per_s=0` (backing up straight) and `smooth_heading=0` (steering by the
bilinear gradient; drive mode steers by the continuous one) (`closed_loop.balancing_defaults`;
overridable with --navigator).
Pass `--json results/maze_balance.json --plots results/maze_balance` to keep the drive-mode
results.

`--careful`: the node graph's careful-exploring overlay (`ubot5_planner/config/
careful_exploring.yaml`: the arms sweep, the robot creeps where the way is new; see
maze/careful_profile.py) under any explicit override, with a `careful_profile.TIME_LIMIT_S`
limit.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import statistics

import numpy as np

from ubot5_experiments.framework import (
    ExperimentOptions,
    ExperimentResult,
    Progress,
    finite_median,
    numeric_overrides,
)

NAME = "maze"
DESCRIPTION = "cross random unknown 5 m mazes by touch: success, path ratio, contacts (ch. 5)"
DEFAULT_TRIALS = 20
QUICK_TRIALS = 2
QUICK_TIME_LIMIT_S = 60.0
TIME_LIMIT_S = 900.0  # the issue sets none; at the explore speed a long maze takes ~10 min


def _trial(args):
    import os
    import sys

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    (maze_seed, time_limit_s, plots_dir, animate, balance, navigator, compliance, sweep,
     trial) = args
    from pathlib import Path

    from ubot5_planner.occupancy_grid import GridGeometry
    from ubot5_sim.maze_generator import generate_maze

    from ubot5_experiments.maze.closed_loop import TrialSettings, run_trial
    from ubot5_experiments.maze.pictures import trial_animation, trial_figure

    settings = TrialSettings(time_limit_s=time_limit_s, balance=balance, navigator=navigator,
                             compliance=compliance, sweep=sweep, **trial)

    def report(now, state, bumps):
        print(f"  maze {maze_seed}: t = {now:.0f} s, {state}, {bumps} bumps", file=sys.stderr,
              flush=True)

    result = run_trial(maze_seed, settings, progress=report)
    maze = generate_maze(maze_seed)
    geometry = GridGeometry(maze.size_m, maze.size_m, maze.size_m / settings.grid_cells,
                            *maze.origin_m)
    plots = Path(plots_dir)
    plots.mkdir(parents=True, exist_ok=True)
    figure = trial_figure(result, maze, geometry, plots / f"maze_{maze_seed}.png")
    gif = None
    if animate:
        gif = trial_animation(result, maze, geometry, plots / f"maze_{maze_seed}.gif")
    summary = {"seed": maze_seed, "success": result.success, "state": result.state,
               "time_s": result.time_s, "driven_m": result.driven_m,
               "shortest_m": result.shortest_m, "path_ratio": result.path_ratio,
               "bumps": result.bumps, "turn_stalls": result.turn_stalls,
               "side_touches": result.side_touches, "side_touch_log": result.side_touch_log,
               "side_slides": result.side_slides,
               "bump_shrinks": result.bump_shrinks,
               "bump_growths": result.bump_growths,
               "body_collisions": result.body_collisions,
               "body_collision_links": result.body_collision_links,
               "body_collision_episodes": result.body_collision_episodes,
               "peak_contact_force_n": result.peak_contact_force_n,
               "peak_contact_force_10ms_n": result.peak_contact_force_10ms_n,
               "peak_force_context": result.peak_force_context,
               "touch_episodes": result.touch_episodes,
               "odometry_error_m": result.odometry_error_m,
               "border_corrections": result.border_corrections,
               "localized_error_m": result.localized_error_m,
               "border_correction_log": result.border_correction_log,
               "normal_errors_deg": result.normal_errors_deg,
               "solve_ms_median": result.solve_ms_median, "message": result.message,
               "falls": result.falls,
               "figure": str(figure), "gif": str(gif) if gif else None}
    return summary


def _extra_args(extra):
    parser = argparse.ArgumentParser(prog="scripts/experiment maze", add_help=False)
    parser.add_argument("--balance", action="store_true",
                        help="balancing on two wheels instead of drive mode (issue 8)")
    parser.add_argument("--careful", action="store_true",
                        help="careful exploring (ubot5_planner/config/careful_exploring.yaml) "
                             "under the explicit overrides; a longer time limit")
    parser.add_argument("--time-limit", type=float, default=None, metavar="S",
                        help=f"simulated seconds a trial may take (default {TIME_LIMIT_S:g}; "
                             "with --careful its profile's; --quick: "
                             f"{QUICK_TIME_LIMIT_S:g})")
    parser.add_argument("--mazes", default="",
                        help="comma-separated trial indices k to run (seeds 1000 * seed + k); "
                             "default: 0 .. trials - 1")
    parser.add_argument("--navigator", action="append", default=[], metavar="FIELD=VALUE",
                        help="a NavigatorConfig field to change (repeatable; for A/B runs)")
    parser.add_argument("--compliance", action="append", default=[], metavar="FIELD=VALUE",
                        help="a ComplianceConfig field to change (repeatable; for A/B runs)")
    parser.add_argument("--sweep", action="append", default=[], metavar="FIELD=VALUE",
                        help="an ArmSweepConfig field to change (repeatable; period_s > 0 "
                             "turns the bumper arms' sweep on; with it use --trial-setting "
                             "contact_on_threshold_n=5)")
    parser.add_argument("--trial-setting", action="append", default=[], metavar="FIELD=VALUE",
                        help="a numeric TrialSettings field to change (repeatable; e.g. "
                             "rearm_detector=1, contact_on_threshold_n=3)")
    args, unknown = parser.parse_known_args(list(extra))
    if unknown:
        raise SystemExit(f"maze: unknown options {unknown}")
    try:
        args.mazes = [int(k) for k in args.mazes.split(",") if k.strip()]
        args.navigator = numeric_overrides(args.navigator)
        args.compliance = numeric_overrides(args.compliance)
        args.sweep = _sweep_overrides(args.sweep)
        args.trial_setting = _trial_overrides(args.trial_setting)
    except ValueError as exc:
        raise SystemExit(f"maze: {exc}") from exc
    if any(k < 0 for k in args.mazes):
        raise SystemExit("maze: --mazes takes indices >= 0")
    if args.time_limit is not None and not (math.isfinite(args.time_limit)
                                            and args.time_limit > 0):
        raise SystemExit("maze: --time-limit takes a number of seconds > 0")
    if args.careful:
        from ubot5_experiments.maze.careful_profile import ProfileError, load_overrides

        try:
            profile = load_overrides()
        except ProfileError as exc:
            raise SystemExit(f"maze: --careful: {exc}") from exc
        for kind in ("navigator", "sweep", "compliance", "trial_setting"):
            setattr(args, kind, {**profile[kind], **getattr(args, kind)})
    return args


def _sweep_overrides(items) -> dict:
    """FIELD=VALUE strings for ArmSweepConfig, checked by building one."""
    from dataclasses import fields

    from ubot5_planner.arm_sweep import ArmSweepConfig, ArmSweepError

    names = {f.name for f in fields(ArmSweepConfig)}
    out = numeric_overrides(items)
    unknown = sorted(set(out) - names)
    if unknown:
        raise ValueError(f"--sweep takes {sorted(names)}, got {unknown}")
    try:
        ArmSweepConfig(**out)
    except (ArmSweepError, TypeError) as exc:
        raise ValueError(f"--sweep: {exc}") from exc
    return out


def _trial_overrides(items) -> dict:
    """FIELD=VALUE strings for TrialSettings' numeric fields (bool fields take 0 / 1)."""
    from dataclasses import fields

    from ubot5_experiments.maze.closed_loop import TrialSettings

    kinds = {f.name: f.type for f in fields(TrialSettings)
             if f.type in ("bool", "int", "float")}
    out = {}
    for name, value in numeric_overrides(items).items():
        if name not in kinds or isinstance(value, tuple):
            raise ValueError(f"--trial-setting takes one of {sorted(kinds)} with one value, "
                             f"got {name!r}")
        out[name] = {"bool": bool, "int": int, "float": float}[kinds[name]](value)
    return out


def trial_time_limit_s(quick: bool, careful: bool, explicit_s: float | None) -> float:
    """A trial's time limit [s]: `--time-limit`, else the quick run's, the careful
    profile's or the default."""
    if explicit_s is not None:
        return explicit_s
    if quick:
        return QUICK_TIME_LIMIT_S
    if careful:
        from ubot5_experiments.maze.careful_profile import TIME_LIMIT_S as careful_limit_s

        return careful_limit_s
    return TIME_LIMIT_S


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    extra = _extra_args(options.extra)
    balance = extra.balance
    trials = options.trials or (QUICK_TRIALS if options.quick else DEFAULT_TRIALS)
    indices = extra.mazes or list(range(trials))
    trials = len(indices)
    jobs = max(1, min(options.jobs, 2))
    if options.jobs > 2:
        progress.log("maze: --jobs capped at 2 (shared 2-core machine)")
    time_limit = trial_time_limit_s(options.quick, extra.careful, extra.time_limit)
    seeds = [1000 * options.seed + k for k in indices]
    plots = options.plots_dir
    tasks = [(s, time_limit, str(plots), k == 0, balance, extra.navigator, extra.compliance,
              extra.sweep, extra.trial_setting) for k, s in enumerate(seeds)]
    progress.log(f"maze: {trials} mazes, {'balancing' if balance else 'drive mode'}")
    results = []
    plots.mkdir(parents=True, exist_ok=True)
    log = plots / "trials.jsonl"  # one line per finished trial, for long runs
    log.write_text("")

    def finished(k, summary):
        results.append(summary)
        with log.open("a") as stream:
            stream.write(json.dumps(summary) + "\n")
        progress.update("mazes", k + 1, trials, _detail(summary))

    if jobs == 1:
        for k, task in enumerate(tasks):
            finished(k, _trial(task))
    else:
        with multiprocessing.get_context("spawn").Pool(jobs) as pool:
            for k, summary in enumerate(pool.imap_unordered(_trial, tasks)):
                finished(k, summary)
    results.sort(key=lambda r: r["seed"])
    gifs = [r["gif"] for r in results if r["gif"]]
    successes = [r for r in results if r["success"]]
    ratios = [r["path_ratio"] for r in successes]
    metrics = {
        "trials": trials, "successes": len(successes),
        "success_rate": len(successes) / trials,
        "median_path_ratio": finite_median(ratios),
        "body_collisions": int(sum(r["body_collisions"] for r in results)),
        "mean_peak_contact_force_n": float(np.mean([r["peak_contact_force_n"]
                                                    for r in results])),
        "max_peak_contact_force_n": float(max(r["peak_contact_force_n"] for r in results)),
        "mean_peak_contact_force_10ms_n": float(np.mean([r["peak_contact_force_10ms_n"]
                                                         for r in results])),
        "median_time_s": finite_median([r["time_s"] for r in successes]),
        "median_bumps": statistics.median(r["bumps"] for r in results),
        "turn_stalls": int(sum(r.get("turn_stalls", 0) for r in results)),
        "side_touches": int(sum(r.get("side_touches", 0) for r in results)),
        "side_slides": int(sum(r.get("side_slides", 0) for r in results)),
        "bump_shrinks": int(sum(r.get("bump_shrinks", 0) for r in results)),
        "bump_growths": int(sum(r.get("bump_growths", 0) for r in results)),
        "median_odometry_error_m": statistics.median(r["odometry_error_m"] for r in results),
        "median_localized_error_m": statistics.median(
            r.get("localized_error_m", r["odometry_error_m"]) for r in results),
        "border_corrections": int(sum(r.get("border_corrections", 0) for r in results)),
        "median_normal_error_deg": finite_median(
            [e for r in results for e in r.get("normal_errors_deg", [])]),
        "median_solve_ms": statistics.median(r["solve_ms_median"] for r in results),
        "time_limit_s": time_limit, "maze_seeds": seeds, "per_trial": results,
        "mode": "balance" if balance else "drive", "careful": extra.careful,
        "falls": int(sum(r["falls"] for r in results)),
        "leaning_on_a_wall": sum(r["state"] == "leaning on a wall" for r in results),
        "navigator_overrides": extra.navigator, "compliance_overrides": extra.compliance,
        "trial_overrides": extra.trial_setting, "sweep_overrides": extra.sweep,
    }
    rows = [(r["seed"], "yes" if r["success"] else r["state"], f"{r['time_s']:.0f}",
             f"{r['path_ratio']:.2f}", r["bumps"], r["body_collisions"],
             f"{r['peak_contact_force_n']:.1f}", f"{r['odometry_error_m']:.2f}")
            for r in results]
    notes = [f"success {len(successes)}/{trials} (target >= 95 %), median path ratio "
             f"{metrics['median_path_ratio']:.2f} (<= 2.0), body collisions "
             f"{metrics['body_collisions']} (0), mean peak contact force "
             f"{metrics['mean_peak_contact_force_n']:.1f} N (<= 10 N), median contact-normal "
             f"error {metrics['median_normal_error_deg']:.1f} deg"
             + (f", falls {metrics['falls']} (0), ended leaning on a wall "
                f"{metrics['leaning_on_a_wall']}" if balance else "")]
    artifacts = [plots / f"maze_{s}.png" for s in seeds] + ([plots / gifs[0].split("/")[-1]]
                                                            if gifs else [])
    return ExperimentResult(metrics=metrics,
                            table_header=("maze seed", "success", "time [s]", "path ratio",
                                          "bumps", "body collisions", "peak force [N]",
                                          "odometry error [m]"),
                            table_rows=rows, notes=notes, artifacts=artifacts)


def _detail(r) -> str:
    return (f"seed {r['seed']}: {'reached' if r['success'] else r['state']} in "
            f"{r['time_s']:.0f} s, {r['bumps']} bumps, ratio {r['path_ratio']:.2f}")
