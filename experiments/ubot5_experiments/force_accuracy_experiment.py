"""The thesis's endpoint-force accuracy experiment (3.3), reproduced and beaten.

The right arm at 29 grid locations in front of the robot and below the shoulder; reference
forces of 2, 4 and 8 N along +-x, +-y, +-z from the simulator's fixture; the project's method
and the thesis's baseline side by side on the same simulated robot (`--seed`). See
force_accuracy/procedures.py for the two methods.
"""

from __future__ import annotations

import json
import multiprocessing
from dataclasses import dataclass

import numpy as np

from ubot5_experiments.force_accuracy.grid import (
    calibration_postures,
    grid_locations,
)
from ubot5_experiments.force_accuracy.report import markdown_tables, plots, write_csv
from ubot5_experiments.force_accuracy.scoring import (
    DIRECTIONS,
    direction_errors_deg,
    summarise,
)
from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress

NAME = "force_accuracy"
DESCRIPTION = "endpoint force accuracy at 29 grid locations, 2/4/8 N, project vs thesis baseline"
LOADS_N = (2.0, 4.0, 8.0)
ARM = "right"
CALIBRATION_FORCE_N = 6.0
METHODS = ("project", "baseline")
# Targets of issue 3 for the project's method: (median, max) direction error [deg] per load.
TARGETS_DEG = {2.0: (5.0, 15.0), 4.0: (3.0, 8.0), 8.0: (2.0, 5.0)}
TARGET_MAGNITUDE_FRACTION = 0.05


@dataclass(frozen=True)
class _Task:
    seed: int
    label: int
    posture_rad: tuple
    gains: dict
    loads_n: tuple


def _calibrate(seed: int, postures: list) -> dict:
    from ubot5_experiments.force_accuracy.procedures import (
        ArmSensing,
        calibrate_breakaway_gains,
    )
    from ubot5_experiments.force_accuracy.robot_harness import SensedRobot

    robot = SensedRobot(seed)
    try:
        return calibrate_breakaway_gains(ArmSensing(robot, ARM), postures, CALIBRATION_FORCE_N)
    finally:
        robot.close()


def _measure_location(task: _Task) -> list[dict]:
    """Both methods at one grid location, on a fresh copy of the seed's robot."""
    from ubot5_experiments.force_accuracy.procedures import ArmSensing
    from ubot5_experiments.force_accuracy.robot_harness import SensedRobot

    robot = SensedRobot(task.seed)
    samples = []
    try:
        sensing = ArmSensing(robot, ARM, gains=task.gains)
        robot.move_to(sensing.joints, np.array(task.posture_rad))
        references = [(load, name, load * np.array(axis, float))
                      for load in task.loads_n for name, axis in DIRECTIONS.items()]
        for load, name, force in references:
            sensing.baseline_tare()
            robot.fixture.apply(ARM, force)
            estimate = sensing.baseline_read()
            robot.fixture.clear(ARM)
            samples.append(_sample("baseline", task.label, load, name, force, estimate, {}))
        tare = sensing.project_tare()
        for load, name, force in references:
            robot.fixture.apply(ARM, force)
            estimate = sensing.project_read()
            robot.fixture.clear(ARM)
            samples.append(_sample("project", task.label, load, name, force, estimate, tare))
    finally:
        robot.close()
    return samples


def _sample(method, label, load, direction, reference, estimate, tare) -> dict:
    errors = direction_errors_deg(estimate, reference)
    magnitude = float(np.linalg.norm(estimate))
    return {"method": method, "location": label, "load_n": load, "direction": direction,
            "fx_n": float(estimate[0]), "fy_n": float(estimate[1]), "fz_n": float(estimate[2]),
            "magnitude_n": magnitude, "magnitude_error_n": magnitude - load, **errors,
            "tare_settle_wait_s": tare.get("settle_wait_s"),
            "stiction_routine_s": tare.get("stiction_s")}


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    from ubot5_force.arm_kinematics import load_arm

    out = options.plots_dir
    out.mkdir(parents=True, exist_ok=True)
    geom = load_arm(ARM)
    locations = grid_locations(geom)
    if options.quick:
        locations = locations[::7]
    progress.log(f"{len(locations)} grid locations, loads {LOADS_N} N, seed {options.seed}; "
                 f"{options.jobs} job(s)")
    context = multiprocessing.get_context("spawn")
    with context.Pool(max(1, options.jobs)) as pool:
        progress.log("calibration: breakaway currents under known loads at "
                     "5 postures off the evaluation grid")
        calibration = pool.apply(_calibrate, (options.seed, calibration_postures(geom)))
        (out / "calibration.json").write_text(json.dumps(calibration, indent=2))
        progress.log("calibration: " + ", ".join(
            f"{j.split('_')[2]}: scale {f['current_scale']:.3f}, eta {f['efficiency']:.3f}"
            for j, f in calibration["fits"].items() if "error" not in f))
        tasks = [_Task(options.seed, loc.label, tuple(loc.posture_rad), calibration["gains"],
                       LOADS_N) for loc in locations]
        samples = []
        for done, result in enumerate(pool.imap_unordered(_measure_location, tasks), 1):
            samples += result
            progress.update("grid locations", done, len(tasks))
    samples.sort(key=lambda s: (s["method"], s["load_n"], s["location"], s["direction"]))
    metrics = {method: {f"{load:g}": summarise([s for s in samples if s["method"] == method
                                                 and s["load_n"] == load], load)
                        for load in LOADS_N} for method in METHODS}
    metrics["calibration"] = calibration["fits"]
    metrics["locations"] = len(locations)
    project = metrics["project"]
    metrics["targets_met"] = all(
        project[f"{load:g}"]["median_direction_error_deg"] <= med
        and project[f"{load:g}"]["max_direction_error_deg"] <= mx
        and project[f"{load:g}"]["mean_abs_magnitude_error_fraction"] <= TARGET_MAGNITUDE_FRACTION
        for load, (med, mx) in TARGETS_DEG.items())
    artifacts = [write_csv(out / "samples.csv", samples)]
    tables = out / "tables.md"
    tables.write_text(markdown_tables(samples, METHODS, LOADS_N))
    artifacts += [tables, out / "calibration.json", *plots(samples, METHODS, LOADS_N, out)]
    rows = []
    for method in METHODS:
        for load in LOADS_N:
            m = metrics[method][f"{load:g}"]
            med, mx = TARGETS_DEG[load]
            target = f"<= {med:g} / {mx:g}, {100 * TARGET_MAGNITUDE_FRACTION:g} %" if (
                method == "project") else "thesis: " + {2.0: "2.06 N, ~90 deg max",
                                                        4.0: "3.89 N", 8.0: "7.44 N, <30 deg max"
                                                        }[load]
            rows.append((method, f"{load:g}", m["mean_magnitude_n"],
                         f"{100 * m['mean_abs_magnitude_error_fraction']:.1f} %",
                         m["median_direction_error_deg"], m["p95_direction_error_deg"],
                         m["max_direction_error_deg"], target))
    notes = [f"targets met (project, every load): {metrics['targets_met']}"]
    return ExperimentResult(
        metrics=metrics,
        table_header=("method", "load [N]", "mean |f| [N]", "mean abs mag err",
                      "median dir err [deg]", "p95", "max", "target (median / max, mag)"),
        table_rows=rows, artifacts=artifacts, notes=notes)
