"""Kinematic conditioning of the arms (thesis chapter 4, section 5.2.1; issue 4).

Writes the Figure 4.4 sensitivity maps (force left, velocity right; grayscale, dark = good
sensing, unreachable black), 3-D stick plots of the best force, velocity and bumper postures,
the hybrid bumper map with its feasible region (like Figure 5.1), and the bumper config the
maze navigator reads. Metrics: best_force_config, best_velocity_config, bumper_config (joint
angles in rad with their scores), map_seconds, search_seconds.

Extra options: `--bumper-config PATH` (default: ubot5_force's config/bumper_posture.yaml on a
full run; in the plots directory only with --quick), `--no-bumper-config`.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress

NAME = "conditioning"
DESCRIPTION = "arm force/velocity sensitivity maps, best sensing and bumper postures (ch. 4)"

MAP_SIZE = 200
SEARCH_RESOLUTION_DEG = 5.0
BUMPER_RESOLUTION_DEG = 1.0
QUICK_SEARCH_RESOLUTION_DEG = 15.0
QUICK_BUMPER_RESOLUTION_DEG = 5.0
SAMPLING_DIRECTIONS = (8, 36, 360, 3600)


def _json_safe(value):
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else str(float(value))
    if isinstance(value, np.integer):
        return int(value)
    return value


def _extra_args(extra):
    parser = argparse.ArgumentParser(prog="scripts/experiment conditioning", add_help=False)
    parser.add_argument("--bumper-config", type=Path, default=None)
    parser.add_argument("--no-bumper-config", action="store_true")
    args, unknown = parser.parse_known_args(list(extra))
    if unknown:
        raise SystemExit(f"conditioning: unknown options {unknown}")
    return args


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _map_figure(sensitivity, geom, path: Path, saturation_percentile=95.0) -> Path:
    from ubot5_force.sensitivity_map import to_image

    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2))
    half = sensitivity.x[-1] + (sensitivity.x[1] - sensitivity.x[0]) / 2
    extent = (-half, half, -half, half)
    for ax, values, title, unit in (
            (axes[0], sensitivity.force_major, "horizontal force ellipse", "N/(N m)"),
            (axes[1], sensitivity.velocity_major, "horizontal velocity ellipse",
             "(m/s)/(rad/s)")):
        finite = sensitivity.reachable & np.isfinite(values)
        top = float(np.percentile(values[finite], saturation_percentile))
        image = to_image(values, sensitivity.reachable, scale_max=top)
        shown = ax.imshow(image, cmap="gray", vmin=0, vmax=255, extent=extent,
                          interpolation="nearest")
        ax.plot(0, 0, "+", color="tab:red", ms=10)
        ax.set_title(f"major semi-axis of the {title}\n(white >= {top:.3g} {unit})", fontsize=10)
        ax.set_xlabel("x forward of the shoulder [m]")
        ax.set_ylabel("z above the shoulder [m]")
        bar = fig.colorbar(shown, ax=ax, fraction=0.046, pad=0.03,
                           ticks=np.linspace(0, 255, 5))
        bar.ax.set_yticklabels([f"{top * t:.3g}" for t in np.linspace(0, 1, 5)])
        bar.set_label(unit)
    fig.suptitle(f"{geom.side} arm, pan {sensitivity.pan:g} rad, twist {sensitivity.twist:g} rad"
                 ": dark = sensitive, black = unreachable (thesis Figure 4.4)", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _bumper_figure(geom, bumper, restrictions, path: Path) -> Path:
    """Hybrid score over the bumper's (tilt, elbow) map, feasible region and choice."""
    from ubot5_force.posture_search import bumper_feasible, hybrid_score
    from ubot5_force.sensitivity_map import compute_map

    plt = _plt()
    m = compute_map(geom, MAP_SIZE, pan=bumper.positions_rad[1], twist=bumper.positions_rad[2])
    ee = np.where(m.reachable[..., None], m.end_effector, 0.0)
    feasible = m.reachable & bumper_feasible(geom, ee, restrictions)
    score = hybrid_score(m.force_major, m.velocity_major,
                         bumper.extra["force_major_best_feasible"],
                         bumper.extra["velocity_major_best_feasible"],
                         restrictions.force_weight)
    shown = np.where(m.reachable, np.minimum(score, 4.0), 1.0)
    rgb = plt.get_cmap("gray")(0.1 + 0.9 * (shown - 1.0) / 3.0)  # dark = good, as Fig. 4.4
    outside = m.reachable & ~feasible
    rgb[outside, :3] = 0.55 * rgb[outside, :3] + 0.45 * np.array([0.15, 0.3, 0.75])
    rgb[~m.reachable] = (0, 0, 0, 1)
    half = m.x[-1] + (m.x[1] - m.x[0]) / 2
    x0, z0 = geom.shoulder[0], geom.shoulder[2]
    fig, ax = plt.subplots(figsize=(6.4, 6))
    ax.imshow(rgb, origin="lower", extent=(x0 - half, x0 + half, z0 - half, z0 + half),
              interpolation="nearest")
    front = geom.body_front_x
    lines = [(front + restrictions.front_margin_m, "v", "front margin"),
             (front + restrictions.max_ahead_m, "v", "max ahead"),
             (geom.ground_z + restrictions.min_height_above_ground_m, "h", "min height")]
    if restrictions.max_height_above_shoulder_m is not None:
        lines.append((z0 + restrictions.max_height_above_shoulder_m, "h", "max height"))
    for value, kind, label in lines:
        (ax.axvline if kind == "v" else ax.axhline)(value, color="tab:orange", lw=1, ls="--")
        ax.annotate(label, (value, z0 + half * 0.92) if kind == "v" else (x0 - half * 0.95, value),
                    color="tab:orange", fontsize=8, rotation=90 if kind == "v" else 0,
                    va="top" if kind == "v" else "bottom")
    ax.axvline(front, color="tab:blue", lw=1)
    ax.annotate("body front", (front, z0 + half * 0.92), color="tab:blue", fontsize=8,
                rotation=90, va="top")
    ax.plot(bumper.end_effector[0], bumper.end_effector[2], "o", mfc="none", mec="tab:red",
            ms=12, mew=2, label=f"bumper posture, score {bumper.score:.3f}")
    ax.plot(x0, z0, "+", color="tab:orange", ms=10, label="shoulder")
    ax.set_xlabel("base x [m]")
    ax.set_ylabel("base z [m]")
    ax.set_title(f"hybrid bumper score max(F/F*, V/V*) at pan {bumper.positions_rad[1]:g}, "
                 f"twist {bumper.positions_rad[2]:g} rad\n(dark = 1 = best, white >= 4; "
                 "bluish = outside the restrictions; black = unreachable)", fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _box_edges(shape):
    half = np.asarray(shape.size) / 2
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    points = shape.centre + (corners * half) @ shape.rotation.T
    edges = [(i, j) for i in range(8) for j in range(i + 1, 8)
             if np.sum(corners[i] != corners[j]) == 1]
    return [(points[i], points[j]) for i, j in edges]


def _posture_figure(posture, title: str, path: Path) -> Path:
    from ubot5_force.arm_kinematics import (
        body_shapes,
        elbow_position,
        forward_kinematics,
        jacobian,
        load_arm,
    )
    from ubot5_force.ellipsoids import FORCE, VELOCITY, plane_cut

    plt = _plt()
    fig = plt.figure(figsize=(6.4, 6))
    ax = fig.add_subplot(projection="3d")
    for shape in body_shapes():
        if shape.kind == "box":
            for a, b in _box_edges(shape):
                ax.plot(*np.stack((a, b)).T, color="0.35", lw=0.8)
        elif shape.kind == "cylinder":
            radius = shape.size[0]
            t = np.linspace(0, 2 * np.pi, 40)
            ring = np.stack((radius * np.cos(t), radius * np.sin(t), 0 * t), axis=-1)
            for dz in (-shape.size[1] / 2, shape.size[1] / 2):
                pts = shape.centre + (ring + [0, 0, dz]) @ shape.rotation.T
                ax.plot(*pts.T, color="0.2", lw=0.8)
    q = posture.positions_rad
    for side in ("left", "right"):
        geom = load_arm(side)
        points = np.stack((geom.shoulder, elbow_position(geom, q), forward_kinematics(geom, q)))
        ax.plot(*np.stack((geom.shoulder * [1, 0, 1], geom.shoulder)).T, color="0.35", lw=2)
        ax.plot(*points.T, color="tab:orange", lw=4, solid_capstyle="round")
        ax.scatter(*points[-1], s=120, color="tab:orange", edgecolor="k", depthshade=False)
        jac = jacobian(geom, q)
        t = np.linspace(0, 2 * np.pi, 80)
        for kind, colour in ((FORCE, "tab:red"), (VELOCITY, "tab:blue")):
            cut = plane_cut(kind, jac)
            scale = 0.12 / cut.major if math.isfinite(cut.major) and cut.major > 0 else 0.0
            ring = (np.outer(np.cos(t), cut.major_direction) * cut.major
                    + np.outer(np.sin(t), cut.minor_direction) * cut.minor) * scale
            ax.plot(*(points[-1] + ring).T, color=colour, lw=1.5,
                    label=f"horizontal {kind} ellipse" if side == "right" else None)
    g = load_arm("right")
    size = 0.5
    gx, gy = np.meshgrid(np.linspace(-size, size, 6), np.linspace(-size, size, 6))
    ax.plot_wireframe(gx, gy, np.full_like(gx, g.ground_z), color="0.8", lw=0.5)
    ax.set_xlim(-size, size)
    ax.set_ylim(-size, size)
    ax.set_zlim(g.ground_z, g.ground_z + 2 * size)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.view_init(elev=18, azim=-50)
    deg = ", ".join(f"{math.degrees(v):.1f}" for v in q)
    ax.set_title(f"{title}\n(tilt, pan, twist, elbow) = ({deg}) deg\n"
                 f"force {posture.force_major:.3g} x {posture.force_minor:.3g} N/(N m), "
                 f"velocity {posture.velocity_major:.3g} x {posture.velocity_minor:.3g} "
                 "(m/s)/(rad/s)\n(ellipses drawn with major semi-axis 0.12 m)", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _sampling_errors(geom, postures, seed):
    """Relative error of the thesis's sampled major axis against the exact one.

    Over 500 random configurations and the three chosen postures; the worst cases are nearly
    singular, very eccentric ellipses (error <= (e^2 - 1) sin^2(pi / 2n) / 2 for n rays).
    """
    from ubot5_force.arm_kinematics import jacobian
    from ubot5_force.ellipsoids import FORCE, VELOCITY, plane_cut, sampled_major_axis

    rng = np.random.default_rng(seed)
    q = np.concatenate([rng.uniform(geom.lower, geom.upper, (500, 4))]
                       + [p.positions_rad[None] for p in postures])
    jac = jacobian(geom, q)
    out = {}
    for kind in (FORCE, VELOCITY):
        exact = plane_cut(kind, jac).major
        keep = np.isfinite(exact) & (exact > 0)
        rows = {}
        for n in SAMPLING_DIRECTIONS:
            estimate, _ = sampled_major_axis(kind, jac[keep], n_directions=n)
            error = (exact[keep] - estimate) / exact[keep]
            rows[str(n)] = {"median": float(np.median(error)),
                            "p95": float(np.percentile(error, 95)), "max": float(error.max())}
        out[kind] = rows
    return out


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    from ubot5_force.arm_kinematics import load_arm
    from ubot5_force.posture_search import (
        DEFAULT_BUMPER_CONFIG,
        BumperRestrictions,
        bumper_config,
        grid_size,
        joint_grid,
        search_best,
        search_bumper,
        write_bumper_config,
    )
    from ubot5_force.sensitivity_map import compute_map, write_map_pngs

    extra = _extra_args(options.extra)
    plots = Path(options.plots_dir or Path("results") / NAME)
    plots.mkdir(parents=True, exist_ok=True)
    search_deg = QUICK_SEARCH_RESOLUTION_DEG if options.quick else SEARCH_RESOLUTION_DEG
    bumper_deg = QUICK_BUMPER_RESOLUTION_DEG if options.quick else BUMPER_RESOLUTION_DEG
    geom = load_arm("right")  # the thesis's figures show the right arm; the left mirrors it
    artifacts, notes = [], []

    start = time.perf_counter()
    sensitivity = compute_map(geom, MAP_SIZE)
    map_seconds = time.perf_counter() - start
    progress.log(f"{MAP_SIZE} x {MAP_SIZE} sensitivity map in {map_seconds:.3f} s")
    artifacts += list(write_map_pngs(sensitivity, plots))
    artifacts.append(_map_figure(sensitivity, geom, plots / "sensitivity_maps.png"))

    resolution = math.radians(search_deg)
    total = grid_size(joint_grid(geom, resolution))
    start = time.perf_counter()
    best = search_best(geom, resolution,
                       progress=lambda done, n: progress.update("posture search", done, n))
    search_seconds = time.perf_counter() - start
    progress.log(f"{total} configurations at {search_deg:g} deg in {search_seconds:.2f} s")
    unguarded = search_best(geom, resolution, velocity_min_singular_value=0.0)["velocity"]

    restrictions = BumperRestrictions()
    start = time.perf_counter()
    bumper = search_bumper(geom, restrictions, math.radians(bumper_deg))
    bumper_seconds = time.perf_counter() - start
    uncapped = search_bumper(geom, BumperRestrictions(max_height_above_shoulder_m=None),
                             math.radians(bumper_deg))

    command = (f"scripts/experiment {NAME}" + (" --quick" if options.quick else ""))
    config = bumper_config(bumper, produced_by=command)
    config_paths = []
    if not extra.no_bumper_config:
        target = extra.bumper_config or (plots / "bumper_posture.yaml" if options.quick
                                         else DEFAULT_BUMPER_CONFIG)
        config_paths.append(write_bumper_config(target, config))
        if target.resolve() != (plots / "bumper_posture.yaml").resolve():
            config_paths.append(write_bumper_config(plots / "bumper_posture.yaml", config))
    artifacts += config_paths

    for posture, title, name in ((best["force"], "best horizontal force sensing (Fig. 4.5)",
                                  "posture_force.png"),
                                 (best["velocity"], "best horizontal velocity sensing "
                                  "(Fig. 4.6)", "posture_velocity.png"),
                                 (bumper, "bumper posture (Sec. 5.2.1)", "posture_bumper.png")):
        artifacts.append(_posture_figure(posture, title, plots / name))
    artifacts.append(_bumper_figure(geom, bumper, restrictions, plots / "bumper_region.png"))

    bumper_metrics = bumper.as_dict()
    bumper_metrics["config_files"] = [str(p) for p in config_paths]
    metrics = {
        "best_force_config": best["force"].as_dict(),
        "best_velocity_config": best["velocity"].as_dict(),
        "bumper_config": bumper_metrics,
        "map_seconds": map_seconds,
        "search_seconds": search_seconds,
        "bumper_seconds": bumper_seconds,
        "map_size": [MAP_SIZE, MAP_SIZE],
        "map_reachable_fraction": float(sensitivity.reachable.mean()),
        "search_resolution_deg": search_deg,
        "search_configurations": total,
        "bumper_resolution_deg": bumper_deg,
        "velocity_config_without_singularity_guard": unguarded.as_dict(),
        "bumper_config_without_height_cap": uncapped.as_dict(),
        "sampling_relative_error": _sampling_errors(
            geom, (best["force"], best["velocity"], bumper), options.seed),
        "quick": options.quick,
    }

    def row(name, p):
        return (name, *(round(math.degrees(v), 2) + 0.0 for v in p.positions_rad), p.score,
                p.force_major, p.velocity_major, *(round(v, 3) + 0.0 for v in p.end_effector))

    rows = [row("best force", best["force"]), row("best velocity", best["velocity"]),
            row("bumper", bumper), row("velocity, no guard", unguarded),
            row("bumper, no height cap", uncapped)]
    notes.append(f"map {MAP_SIZE}x{MAP_SIZE}: {map_seconds:.3f} s; full search "
                 f"{total} configurations at {search_deg:g} deg: {search_seconds:.2f} s; "
                 f"bumper at {bumper_deg:g} deg: {bumper_seconds:.3f} s")
    notes.append("angles in deg (metrics in rad); F, V = major semi-axes of the horizontal "
                 "force [N/(N m)] and velocity [(m/s)/(rad/s)] ellipses; ee in the base frame")
    notes.append("velocity, no guard: the singular straight arm held sideways, whose "
                 "horizontal velocity ellipse collapses (why the search skips sigma_min < "
                 "0.01 m/rad)")
    if config_paths:
        notes.append(f"bumper config written to {config_paths[0]}")
    return ExperimentResult(
        metrics=_json_safe(metrics),
        table_header=("posture", "tilt", "pan", "twist", "elbow", "score", "F", "V", "ee x",
                      "ee y", "ee z"),
        table_rows=rows, artifacts=artifacts, notes=notes)
