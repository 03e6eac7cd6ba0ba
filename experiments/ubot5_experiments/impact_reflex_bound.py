"""`scripts/experiment impact_reflex_bound`: how small could the compliant wall impact of
issue 5 get with a contact reflex, and how fast would the reflex have to be?

An evaluation-only bound, not a controller: the wall impact of `scripts/experiment
compliance` (0.3 m/s, rubber end-effectors, peak true normal force at 2 kHz, unfiltered),
with an `OracleReflex`: at a fixed delay after the first TRUE contact (simulator truth, so
no detector on the robot could be faster) both arms add a backward push along -x of a given
force, within the controller's current limits, with the controllers run at every physics
step (2 kHz). Delays 0.5-1 ms stand for a reflex in the motor controllers' 2 kHz servo
loop; 2-4 ms are the best that a 500 Hz application loop over the network could do (one or
two samples, no transport delay, a perfect detector). The ratio is against the stiff
(position hold) impact of the same posture, as `impact_force_ratio`.
"""

from __future__ import annotations

import multiprocessing
from pathlib import Path

from ubot5_driver.arm_compliance import ComplianceConfig

from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress

NAME = "impact_reflex_bound"
DESCRIPTION = "bound on the wall-impact ratio with an oracle-triggered contact reflex"

POSTURES = ("bumper", "low_mass")
FORCES_N = (10.0, 20.0, 40.0)
DELAYS_S = (0.0005, 0.001, 0.002, 0.004)
TARGET_RATIO = 0.3
SERVO_DELAY_MAX_S = 0.001  # a reflex in the 2 kHz servo loop: one or two servo cycles
APPLICATION_DELAY_MIN_S = 0.002  # one 500 Hz sample: the least a network loop can take


def _task(args):
    from ubot5_experiments import compliance_trials as trials

    seed, posture, mode, force_n, delay_s = args
    joints = trials.low_mass_bumper_posture() if posture == "low_mass" else None
    reflex = None if force_n is None else trials.OracleReflex(force_n, delay_s)
    result = trials.impact_trial(seed, ComplianceConfig(), mode, posture=joints, reflex=reflex)
    return args, result["peak_force_n"], result["peak_force_per_end_effector_n"], \
        result["max_current_ratio"]


def _figure(rows, stiff, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(POSTURES), figsize=(11, 4), sharey=True)
    for ax, posture in zip(axes, POSTURES):
        free = next(r for r in rows if r["posture"] == posture and r["force_n"] is None)
        ax.axhline(free["ratio"], color="grey", ls=":", label="no reflex (500 Hz)")
        for force in FORCES_N:
            sel = [r for r in rows if r["posture"] == posture and r["force_n"] == force]
            ax.plot([1000 * r["delay_s"] for r in sel], [r["ratio"] for r in sel], "o-",
                    label=f"{force:.0f} N backward push")
        ax.axhline(TARGET_RATIO, color="k", lw=0.8, ls="--", label="target 0.3")
        ax.axvspan(1.9, 4.2, color="tab:red", alpha=0.08)
        ax.set_title(f"{posture} posture (stiff peak {stiff[posture]:.0f} N)")
        ax.set_xlabel("reflex delay after the first true contact [ms]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("compliant / stiff peak contact force")
    axes[0].legend(fontsize=8)
    fig.suptitle("Oracle reflex bound (shaded: the delays a 500 Hz application loop can reach, "
                 "with a perfect detector)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    seed = options.seed
    forces = FORCES_N[1:2] if options.quick else FORCES_N
    delays = DELAYS_S[::3] if options.quick else DELAYS_S
    tasks = []
    for posture in POSTURES:
        tasks += [(seed, posture, "hold", None, 0.0), (seed, posture, "compliant", None, 0.0)]
        tasks += [(seed, posture, "compliant", f, d) for f in forces for d in delays]
    progress.log(f"{len(tasks)} impacts (seed {seed}), {options.jobs} job(s)")
    done_results = {}
    context = multiprocessing.get_context("spawn")
    with context.Pool(max(1, options.jobs)) as pool:
        for done, (args, peak, per_ee, current) in enumerate(
                pool.imap_unordered(_task, tasks), 1):
            done_results[args] = (peak, per_ee, current)
            progress.update("impacts", done, len(tasks), f"{args[1]} {args[2]}")
    stiff = {p: done_results[(seed, p, "hold", None, 0.0)][0] for p in POSTURES}
    rows = []
    for args in tasks:
        _, posture, mode, force, delay = args
        if mode == "hold":
            continue
        peak, per_ee, current = done_results[args]
        rows.append({"posture": posture, "force_n": force, "delay_s": delay,
                     "peak_force_n": peak, "per_end_effector_n": per_ee,
                     "ratio": peak / stiff[posture], "max_current_ratio": current})
    metrics = {"seed": seed, "stiff_peak_force_n": stiff, "cases": rows,
               "target_ratio": TARGET_RATIO}
    for posture in POSTURES:
        reflexes = [r for r in rows if r["posture"] == posture and r["force_n"] is not None]
        for label, in_class in (("servo", lambda d: d <= SERVO_DELAY_MAX_S),
                                ("application", lambda d: d >= APPLICATION_DELAY_MIN_S)):
            ratios = [r["ratio"] for r in reflexes if in_class(r["delay_s"])]
            if ratios:
                metrics[f"best_ratio_{posture}_{label}_rate"] = min(ratios)
    out = Path(options.plots_dir or Path("results") / NAME)
    out.mkdir(parents=True, exist_ok=True)
    artifacts = [_figure(rows, stiff, out / "reflex_bound.png")] if not options.quick else []
    table = []
    for r in rows:
        table.append((r["posture"], "-" if r["force_n"] is None else f"{r['force_n']:.0f} N",
                      "-" if r["force_n"] is None else f"{1000 * r['delay_s']:.1f} ms",
                      f"{r['peak_force_n']:.1f} N",
                      "/".join(f"{v:.0f}" for v in r["per_end_effector_n"]),
                      f"{r['ratio']:.3f}", f"{r['max_current_ratio']:.2f}"))
    notes = ["stiff peaks: " + ", ".join(f"{p} {v:.0f} N" for p, v in stiff.items())]
    for key in sorted(k for k in metrics if k.startswith("best_ratio")):
        notes.append(f"{key} = {metrics[key]:.3f} (target {TARGET_RATIO})")
    return ExperimentResult(
        metrics=metrics,
        table_header=("posture", "push", "delay", "compliant peak", "L/R [N]", "ratio",
                      "I / rating"),
        table_rows=table, artifacts=artifacts, notes=notes)
