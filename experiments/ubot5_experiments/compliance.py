"""`scripts/experiment compliance`: the compliant end-effectors of issue 5 (thesis 5.2.2).

In-process on the simulator core (seed 0, the robot the shipped torque gains were
calibrated on), right arm in the bumper posture unless stated:
- stiffness: fixture-force loading ramps along +-x, +-y (radial spring) and +-z (the
  nonlinear vertical spring); the stiffness is the slope of force over deflection where the
  arm slides (see `compliance_trials.stiffness_trial`); `stiffness_error_pct` is the worst
  direction's |measured - commanded| / commanded;
- free-space 5 cm equilibrium steps along +-x, +-y, +-z: settling time (5 % band), steady-
  state error, no sustained oscillation; with gravity from the model and, as the thesis did,
  held at the torques sensed when compliance switched on;
- wall impact (simulator "drive" mode, rubber end-effector contact): both arms in the bumper
  posture, 0.3 m/s into a wall, stiff (position hold) and compliant. The metric, fixed before
  any run with the rubber contact: the peak of the simulator's true normal contact force
  between the end-effectors and the wall, summed over both, at every physics step (2 kHz),
  unfiltered (the rubber contact lasts ~10-15 ms, 20-30 physics steps, so the physics rate
  resolves it and no sensor bandwidth is assumed); `impact_force_ratio` = compliant / stiff.
  Also: the impulse of the first contact episode and of the first 0.1 s, the base's peak
  deceleration, body-link contacts. The same pair again in the bumper-feasible posture of
  least reflected mass along x (`impact_force_ratio_low_mass_posture`);
- `max_current_ratio`: peak true motor current (simulator truth) over the continuous rating
  in compliant mode, all trials; `max_requested_current_ratio`: the same for what the spring
  law asked before the controller limited it to min(rating, thermal allowance).
"""

from __future__ import annotations

import json
import math
import multiprocessing
from pathlib import Path

import numpy as np
from ubot5_driver.arm_compliance import ComplianceConfig

from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress

NAME = "compliance"
DESCRIPTION = "compliant end-effectors: stiffness, step response, currents, wall impact"

STIFFNESS_DIRECTIONS = (((-1, 0, 0), 15.0), ((1, 0, 0), 15.0), ((0, -1, 0), 15.0),
                        ((0, 1, 0), 15.0), ((0, 0, 1), 10.0), ((0, 0, -1), 15.0))
STEP_DIRECTIONS = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
GRAVITY_SOURCES = ("model", "sensed")
TARGETS = {"impact_force_ratio": 0.3, "stiffness_error_pct": 10.0, "settling_time_s": 1.0,
           "steady_state_error_m": 0.01, "max_current_ratio": 1.0}


def _json_safe(value):
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items() if k != "trace"}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else str(float(value))
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def _task(args):
    from ubot5_experiments import compliance_trials as trials

    kind, seed, params = args
    if kind == "stiffness":
        return kind, params, trials.stiffness_trial(seed, ComplianceConfig(), *params)
    if kind == "step":
        direction, gravity = params
        return kind, params, trials.step_trial(seed, ComplianceConfig(gravity_source=gravity),
                                               direction)
    if kind == "impact":
        mode, posture = params
        joints = trials.low_mass_bumper_posture() if posture == "low_mass" else None
        result = trials.impact_trial(seed, ComplianceConfig(), mode, posture=joints)
        result["posture"] = posture
        return kind, params, result
    raise ValueError(kind)


def _currents(r) -> str:
    return f"{r['max_current_ratio']:.2f} ({r['max_requested_current_ratio']:.2f})"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _step_figure(steps, path: Path) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, gravity in zip(axes, GRAVITY_SOURCES):
        for r in steps:
            if r["gravity_source"] != gravity:
                continue
            tr = r["trace"]
            label = "(" + ", ".join(f"{v:+.0f}" for v in r["direction"]) + ")"
            ax.plot(tr["t_s"], 1000 * tr["progress_m"], label=label)
        ax.axhline(50, color="k", lw=0.8, ls="--")
        ax.set_title(f"5 cm equilibrium steps, gravity: {gravity}")
        ax.set_xlabel("time after the step [s]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("end-effector travel along the step [mm]")
    axes[1].legend(title="direction", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _stiffness_figure(stiffness, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for r in stiffness:
        tr = r["trace"]
        n = tr["n_loading"]
        label = ("(" + ", ".join(f"{v:+.0f}" for v in r["direction"]) + f"): "
                 f"{r['stiffness_measured_n_per_m']:.0f} / {r['stiffness_commanded_n_per_m']:.0f}")
        ax.plot(1000 * tr["deflection_m"], tr["force_n"], lw=0.8, alpha=0.5)
        ax.plot(1000 * tr["deflection_m"][:n], tr["force_n"][:n], lw=1.5, label=label,
                color=ax.lines[-1].get_color())
    ax.set_xlabel("deflection along the force [mm]")
    ax.set_ylabel("fixture force [N]")
    ax.set_title("loading (bold) and unloading ramps; measured / commanded k [N/m]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _impact_figure(impacts, path: Path) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for ax, (start, end) in zip(axes, ((-0.01, 0.3), (-0.002, 0.03))):
        for r in impacts:
            tr = r["trace"]
            sel = (tr["t_s"] >= start) & (tr["t_s"] <= end)
            ax.plot(1000 * tr["t_s"][sel], tr["force_n"][sel], lw=0.9,
                    marker="." if end < 0.1 else None, ms=3,
                    ls="-" if r["posture"] == "bumper" else "--",
                    label=f"{r['mode']}, {r['posture']} posture: peak {r['peak_force_n']:.0f} N")
        ax.set_xlabel("time after first contact [ms]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("end-effectors / wall normal force (truth, 2 kHz, unfiltered) [N]")
    axes[0].set_title("0.3 m/s into a wall, rubber end-effectors; base told to stop at 0.1 s")
    axes[1].set_title("first 30 ms (one dot per physics step)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    from ubot5_experiments.compliance_trials import drive_mode_available

    out = Path(options.plots_dir or Path("results") / NAME)
    out.mkdir(parents=True, exist_ok=True)
    seed = options.seed
    stiffness_dirs = STIFFNESS_DIRECTIONS[:2] if options.quick else STIFFNESS_DIRECTIONS
    step_dirs = STEP_DIRECTIONS[:2] if options.quick else STEP_DIRECTIONS
    tasks = [("stiffness", seed, params) for params in stiffness_dirs]
    tasks += [("step", seed, (d, g)) for g in GRAVITY_SOURCES for d in step_dirs]
    impact = drive_mode_available()
    notes = []
    if impact:
        tasks += [("impact", seed, (mode, posture)) for posture in ("bumper", "low_mass")
                  for mode in ("hold", "compliant")]
    else:
        notes.append("the simulator has no 'drive' mode: wall impact not measured")
    if seed != 0:
        notes.append(f"seed {seed}: the shipped torque gains were calibrated on seed 0")
    progress.log(f"{len(tasks)} trials (seed {seed}), {options.jobs} job(s)")
    results = {"stiffness": [], "step": [], "impact": []}
    context = multiprocessing.get_context("spawn")
    with context.Pool(max(1, options.jobs)) as pool:
        for done, (kind, params, result) in enumerate(pool.imap_unordered(_task, tasks), 1):
            if kind == "step":
                result["gravity_source"] = params[1]
            results[kind].append(result)
            progress.update("trials", done, len(tasks), kind)
    stiffness = sorted(results["stiffness"], key=lambda r: r["direction"])
    steps = sorted(results["step"], key=lambda r: (r["gravity_source"], r["direction"]))
    impacts = sorted(results["impact"], key=lambda r: (r["posture"], r["mode"]))
    model_steps = [r for r in steps if r["gravity_source"] == "model"]
    sensed_steps = [r for r in steps if r["gravity_source"] == "sensed"]
    compliant = stiffness + steps + [r for r in impacts
                                     if r["mode"] == "compliant" and r["posture"] == "bumper"]
    metrics = {
        "seed": seed,
        "stiffness_error_pct": max(r["stiffness_error_pct"] for r in stiffness),
        "settling_time_s": max(r["settling_time_s"] for r in model_steps),
        "steady_state_error_m": max(r["steady_state_error_m"] for r in model_steps),
        "max_current_ratio": max(r["max_current_ratio"] for r in compliant),
        "max_requested_current_ratio": max(r["max_requested_current_ratio"] for r in compliant),
        "sensed_gravity": {
            "settling_time_s": max(r["settling_time_s"] for r in sensed_steps),
            "steady_state_error_m": max(r["steady_state_error_m"] for r in sensed_steps)},
        "stiffness": stiffness, "steps": steps, "impacts": impacts, "targets": TARGETS,
    }
    if impacts:
        from ubot5_experiments.compliance_trials import (
            bumper_posture,
            low_mass_bumper_posture,
            reflected_mass_along_x_kg,
        )

        by = {(r["posture"], r["mode"]): r for r in impacts}
        metrics["impact_force_ratio"] = (by["bumper", "compliant"]["peak_force_n"]
                                         / by["bumper", "hold"]["peak_force_n"])
        metrics["impact_force_ratio_low_mass_posture"] = (
            by["low_mass", "compliant"]["peak_force_n"] / by["low_mass", "hold"]["peak_force_n"])
        for name, joints in (("bumper", bumper_posture()), ("low_mass", low_mass_bumper_posture())):
            q = [joints[f"right_arm_{j}_joint"] for j in ("tilt", "pan", "twist", "elbow")]
            metrics[f"reflected_mass_x_kg_{name}_posture"] = reflected_mass_along_x_kg("right", q)
            metrics[f"{name}_posture_deg"] = [round(math.degrees(v), 2) for v in q]
    metrics["targets_met"] = {
        name: (bool(metrics[name] <= target) if name in metrics else None)
        for name, target in TARGETS.items()}
    artifacts = [_stiffness_figure(stiffness, out / "stiffness_ramps.png"),
                 _step_figure(steps, out / "step_response.png")]
    if impacts:
        artifacts.append(_impact_figure(impacts, out / "impact_force.png"))
    details = out / "trials.json"
    details.write_text(json.dumps(_json_safe(metrics), indent=2) + "\n")
    artifacts.append(details)
    rows = []
    for r in stiffness:
        rows.append(("stiffness " + str(tuple(int(v) for v in r["direction"])),
                     f"{r['stiffness_measured_n_per_m']:.0f} N/m",
                     f"commanded {r['stiffness_commanded_n_per_m']:.0f} N/m, error "
                     f"{r['stiffness_error_pct']:.1f} %", _currents(r)))
    for r in steps:
        rows.append((f"step {tuple(int(v) for v in r['direction'])} ({r['gravity_source']})",
                     f"settle {r['settling_time_s']:.2f} s",
                     f"ss error {1000 * r['steady_state_error_m']:.1f} mm, tail travel "
                     f"{1000 * r['tail_travel_m']:.2f} mm", _currents(r)))
    for r in impacts:
        per_ee = "/".join(f"{v:.0f}" for v in r["peak_force_per_end_effector_n"])
        rows.append((f"impact ({r['mode']}, {r['posture']} posture)",
                     f"peak {r['peak_force_n']:.0f} N",
                     f"L/R {per_ee} N at {r['peak_force_time_ms']:.1f} ms; impulse first "
                     f"{r['first_episode_ms']:.1f} ms {r['impulse_first_episode_n_s']:.2f} N s, "
                     f"0.1 s {r['impulse_impact_n_s']:.2f} N s; peak decel "
                     f"{r['peak_deceleration_before_stop_m_s2']:.1f} m/s^2 (braking "
                     f"{r['peak_deceleration_m_s2']:.1f}); body contact "
                     f"{r['peak_body_contact_force_n']:.0f} N",
                     _currents(r) if r["mode"] == "compliant" else "-"))
    for name, target in TARGETS.items():
        if name in metrics:
            notes.append(f"{name} = {metrics[name]:.3g} (target <= {target:g}): "
                         f"{'met' if metrics[name] <= target else 'NOT met'}")
    return ExperimentResult(
        metrics=_json_safe({k: v for k, v in metrics.items()
                            if k not in ("stiffness", "steps", "impacts")}),
        table_header=("trial", "result", "detail", "peak I / rating (requested)"),
        table_rows=rows, artifacts=artifacts, notes=notes)
