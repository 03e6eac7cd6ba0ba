"""How often a straight approach to a wall end meets the body before a bumper sphere (issue
6's body collisions): `ubot5_force.wall_end_coverage` for the configured bumper posture, the
bumper search with the spheres farther ahead, fixed sphere placements, the best mirrored pair
on a grid (whether the arms reach it or not), and the same search for larger end-effector
spheres (what a hardware change would buy).

Per case: the sphere centres (x, +-y) and radius [m], `encounters`, `body_first`, its
fraction, and the fraction per 15-degree bin of the angle between the wall (from its end)
and the heading. The body is the URDF's non-arm collision shapes; walls are the maze
generator's (thickness and height of `generate_maze`'s mazes). A picture of the fractions by
angle (the robot's sphere radius) is saved (`--plots`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress

NAME = "wall_end_coverage"
DESCRIPTION = "maze: wall ends met by the body before a bumper sphere, by posture (plan view)"

TRIALS = 2000
QUICK_TRIALS = 300
SEARCH_RESOLUTION_DEG = 1.0
FRONT_MARGINS_M = (0.10, 0.15)  # bumper searches with the spheres this far ahead of the body
FIXED_PLACEMENTS_M = ((0.20, 0.188), (0.25, 0.188), (0.25, 0.14), (0.25, 0.10))
# the grid of mirrored pairs searched (sphere centre x, |y|) [m], and a coarser one for --quick
SEARCH_GRID_M = (np.arange(0.14, 0.33, 0.06), np.arange(0.0, 0.22, 0.03))
QUICK_SEARCH_GRID_M = ((0.14, 0.26), (0.06, 0.12, 0.18))
SEARCH_STEP_M = 0.004
SEARCH_FINALISTS = 3  # the best pairs of the quick count scored again with every trial
WHAT_IF_RADII_M = (0.06, 0.08, 0.10)  # end-effector sphere radii searched besides the robot's


def _cases(geom, radius_m: float):
    """(name, sphere centre x, y of the left one, radius) [m]; the right one mirrors it."""
    from ubot5_force.arm_kinematics import forward_kinematics, load_arm
    from ubot5_force.posture_search import (
        BumperRestrictions,
        load_bumper_config,
        search_bumper,
    )

    configured = load_bumper_config()
    left = load_arm("left")
    q = np.array([configured[f"left_arm_{j}_joint"] for j in ("tilt", "pan", "twist",
                                                              "elbow")])
    x, y, _ = forward_kinematics(left, q)
    cases = [("bumper posture (configured)", float(x), float(y), radius_m)]
    for margin in FRONT_MARGINS_M:
        posture = search_bumper(geom, BumperRestrictions(front_margin_m=margin),
                                math.radians(SEARCH_RESOLUTION_DEG)).as_dict()
        x, y, _ = posture["end_effector_xyz_m"]
        degrees = ", ".join(f"{v:g}" for v in posture["positions_deg"])
        cases.append((f"bumper search, front margin {margin:g} m ({degrees} deg)", float(x),
                      abs(float(y)), radius_m))
    cases += [(f"fixed ({x:g}, +-{y:g}) m", x, y, radius_m) for x, y in FIXED_PLACEMENTS_M]
    return cases


def _searched_cases(footprint, radius_m: float, thickness_m: float, trials: int, seed: int,
                    quick: bool, score, progress: Progress):
    """The best mirrored pair on the search grid for the robot's sphere radius and for
    `WHAT_IF_RADII_M`: the grid ranked with a quarter of the trials, its `SEARCH_FINALISTS`
    best scored again with all of them by `score(x, y, radius)`."""
    from ubot5_force.wall_end_coverage import rank_mirrored_placements

    xs, ys = QUICK_SEARCH_GRID_M if quick else SEARCH_GRID_M
    radii = (radius_m, *WHAT_IF_RADII_M)
    cases = []
    for done, radius in enumerate(radii):
        ranked = rank_mirrored_placements(footprint, xs, ys, radius, thickness_m,
                                          trials=max(trials // 4, 100), seed=seed + 1,
                                          step_m=SEARCH_STEP_M)
        best = min(ranked[:SEARCH_FINALISTS],
                   key=lambda p: score(p.x_m, p.abs_y_m, radius).body_first_fraction)
        label = "best mirrored pair on the grid" if radius == radius_m else (
            f"what if the spheres were r {radius:g} m: best pair")
        cases.append((label, best.x_m, best.abs_y_m, radius))
        progress.update("placement searches", done + 1, len(radii), f"r {radius:g} m")
    return cases


def _figure(rows, bin_deg: float, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, by_angle in rows:
        centres = [bin_deg * (k + 0.5) for k in range(len(by_angle))]
        ax.plot(centres, [100 * v for v in by_angle], marker="o", label=name)
    ax.set_xlabel("wall direction from its end, relative to the heading [deg]")
    ax.set_ylabel("met by the body first [%]")
    ax.set_title("Straight approaches to a wall end (plan view)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    from ubot5_force.arm_kinematics import body_shapes, load_arm
    from ubot5_force.contact_detector import END_EFFECTOR_RADIUS_M
    from ubot5_force.wall_end_coverage import (
        ANGLE_BIN_RAD,
        plan_footprint,
        wall_end_coverage,
    )
    from ubot5_sim.maze_generator import generate_maze

    trials = options.trials or (QUICK_TRIALS if options.quick else TRIALS)
    maze = generate_maze(options.seed)
    geom = load_arm("right")
    footprint = plan_footprint(body_shapes(), geom.ground_z, maze.height_m)
    scored = {}

    def score(x, y, radius):
        """The full count for the pair (x, +-y), each pair counted once."""
        key = (float(x), float(y), float(radius))
        if key not in scored:
            scored[key] = wall_end_coverage(footprint, [(x, y), (x, -y)], radius,
                                            maze.thickness_m, trials=trials, seed=options.seed)
        return scored[key]

    cases = _cases(geom, END_EFFECTOR_RADIUS_M) + _searched_cases(
        footprint, END_EFFECTOR_RADIUS_M, maze.thickness_m, trials, options.seed,
        options.quick, score, progress)
    metrics = {"trials": trials, "wall_thickness_m": maze.thickness_m,
               "wall_height_m": maze.height_m, "cases": {}}
    rows, curves = [], []
    for done, (name, x, y, radius) in enumerate(cases):
        result = score(x, y, radius)
        by_angle = [b / e if e else math.nan for b, e in zip(result.body_first_by_angle,
                                                              result.encounters_by_angle)]
        metrics["cases"][name] = {
            "sphere_centre_x_m": x, "sphere_centre_abs_y_m": y, "sphere_radius_m": radius,
            "encounters": result.encounters, "body_first": result.body_first,
            "body_first_fraction": result.body_first_fraction,
            "body_first_fraction_by_angle": by_angle}
        rows.append((name, f"{x:.3f}", f"{y:.3f}", f"{radius:.2f}", result.encounters,
                     result.body_first, f"{100 * result.body_first_fraction:.1f} %"))
        if radius == END_EFFECTOR_RADIUS_M:
            curves.append((name, by_angle))
        progress.update("placements", done + 1, len(cases), name)
    metrics["bumper_posture_body_first_fraction"] = (
        metrics["cases"][cases[0][0]]["body_first_fraction"])
    metrics["best_body_first_fraction"] = min(
        c["body_first_fraction"] for c in metrics["cases"].values()
        if c["sphere_radius_m"] == END_EFFECTOR_RADIUS_M)
    plots = Path(options.plots_dir or Path("results") / NAME)
    plots.mkdir(parents=True, exist_ok=True)
    artifacts = [_figure(curves, math.degrees(ANGLE_BIN_RAD), plots / "body_first_by_angle.png")]
    notes = ["Straight approaches only (a turning robot sweeps its spheres sideways). Each "
             "wall: one segment from its end, random lateral offset (+-0.3 m) and direction.",
             f"Best case with the robot's spheres: {100 * metrics['best_body_first_fraction']:.1f}"
             " % of encounters reach the body first: none of these placements covers the "
             "front (the grid search ignores whether the arms reach a pair).",
             "The what-if rows change the end-effector sphere's radius only (hardware)."]
    return ExperimentResult(
        metrics=metrics,
        table_header=("case", "sphere x [m]", "sphere |y| [m]", "sphere r [m]", "encounters",
                      "body first", "fraction"),
        table_rows=rows, artifacts=artifacts, notes=notes)
