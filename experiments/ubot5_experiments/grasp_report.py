"""Tables and pictures of the grasp experiment: Table 6.1 per trial, a per-trial CSV, the
top view and time series of one grasp, epsilon per probe, normal errors by method."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

_CSV_KEYS = ("diameter_m", "mass_kg", "friction", "offset_m", "required_squeeze_n", "probes",
             "final_epsilon", "displacement_m", "median_normal_error_deg",
             "peak_probe_force_n", "lift_m", "slip_m", "hold_s", "success", "reported_success",
             "reason", "message", "wall_s")


def table_6_1(logs) -> str:
    """Markdown: per trial, one row per probe (Table 6.1) with both normals' epsilon."""
    lines = ["# Table 6.1 per trial: grasp configuration and squared wrench residual", ""]
    for i, log in enumerate(logs):
        spec = log.spec
        lines += [f"## Trial {i}: diameter {spec.diameter_m:.3f} m, mass {spec.mass_kg:.2f} kg,"
                  f" friction {spec.friction:.2f}", "",
                  "| probe | theta_1 [deg] | theta_2 [deg] | epsilon | epsilon (force normals)"
                  " | bucket moved [mm] |", "|---|---|---|---|---|---|"]
        start = log.samples["bucket"][0]
        for record, center in zip(log.records, log.truth_at_record):
            moved = 1000 * float(np.linalg.norm((center - start)[:2]))
            force_eps = ("-" if record.force_epsilon is None
                         else f"{record.force_epsilon:.3f}")
            lines.append(f"| {record.probe} | {record.theta_deg[0]:.0f} | "
                         f"{record.theta_deg[1]:.0f} | {record.epsilon:.3f} | {force_eps} | "
                         f"{moved:.1f} |")
        outcome = log.outcome
        if outcome is None:
            said = "timeout"
        else:
            said = ": ".join(part for part in (outcome.reason, outcome.message) if part)
        lines += ["", f"Outcome: {'success' if outcome and outcome.success else 'failure'}"
                  f" ({said})", ""]
    return "\n".join(lines) + "\n"


def write_csv(path: Path, scores) -> Path:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(("trial",) + _CSV_KEYS)
        for i, s in enumerate(scores):
            writer.writerow((i,) + tuple(s[k] for k in _CSV_KEYS))
    return path


def _plots(logs, scores, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    # One grasp: the first successful trial (else the first).
    pick = next((i for i, s in enumerate(scores) if s["success"]), 0)
    log = logs[pick]
    s = log.samples
    fig, ax = plt.subplots(figsize=(6.5, 6))
    radius = log.spec.diameter_m / 2
    squeeze = next((k for k, phase in enumerate(s["phase"]) if phase == "squeeze"), -1)
    for center, style, label in ((s["bucket"][0], "-", "bucket at the start (truth)"),
                                 (s["bucket"][squeeze], ":", "bucket when the squeeze began")):
        ax.add_patch(plt.Circle(center[:2], radius, fill=False, ls=style, color="tab:blue",
                                label=label))
    for arm, color in (("left", "tab:red"), ("right", "tab:green")):
        ax.plot(s[f"{arm}_x"][:, 0], s[f"{arm}_x"][:, 1], color=color, lw=0.6, alpha=0.5,
                label=f"{arm} end-effector")
    cmap = plt.get_cmap("viridis")
    n = max(1, len(log.records))
    for record in log.records:
        color = cmap((record.probe - 1) / max(1, n - 1))
        for contact in record.contacts:
            p = contact.contact_point_m
            ax.plot(p[0], p[1], "o", color=color, ms=4)
            ax.arrow(p[0], p[1], 0.04 * contact.normal[0], 0.04 * contact.normal[1],
                     color=color, head_width=0.006, length_includes_head=True)
        ax.annotate(str(record.probe), record.contacts[0].contact_point_m[:2] + [0, 0.012],
                    color=color, fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (base frame)")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Trial {pick}: contacts and inward normals per probe (top view)")
    ax.legend(fontsize=7, loc="upper right")
    path = out / "grasp_top_view.png"
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    paths.append(path)

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    t = s["t"]
    start = s["bucket"][0]
    axes[0].plot(t, 100 * np.linalg.norm(s["bucket"][:, :2] - start[:2], axis=1),
                 label="horizontal")
    axes[0].plot(t, 100 * (s["bucket"][:, 2] - start[2]), label="height")
    axes[0].set_ylabel("bucket moved [cm]")
    axes[0].legend(fontsize=8)
    axes[1].plot(t, s["left_force"], label="left", lw=0.8)
    axes[1].plot(t, s["right_force"], label="right", lw=0.8)
    axes[1].set_ylabel("contact force [N]")
    axes[1].legend(fontsize=8)
    for arm in ("left", "right"):
        axes[2].plot(t, s[f"{arm}_current"][:, 1], lw=0.8, label=f"{arm} pan current")
        axes[2].plot(t, s[f"{arm}_limit"][:, 1], lw=0.8, ls="--", label=f"{arm} pan limit")
    axes[2].set_ylabel("current [A]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(fontsize=7, ncol=2)
    for ax in axes:
        for te, phase in log.events:
            if phase in ("approach", "squeeze", "lift", "hold"):
                ax.axvline(te, color="0.8", lw=0.6)
    axes[0].set_title(f"Trial {pick}: bucket, contact forces (truth), pan motor currents")
    path = out / "grasp_time_series.png"
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    paths.append(path)

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for i, log_i in enumerate(logs):
        if log_i.records:
            ax.semilogy([r.probe for r in log_i.records],
                        [max(r.epsilon, 1e-5) for r in log_i.records], "o-", ms=3, lw=0.8,
                        color="tab:blue" if scores[i]["success"] else "tab:red", alpha=0.7)
    ax.axhline(0.006, color="k", ls="--", lw=0.8, label="threshold 0.006")
    ax.set_xlabel("probe")
    ax.set_ylabel("epsilon")
    ax.set_title("Squared wrench residual per probe (blue: success, red: failure)")
    ax.legend(fontsize=8)
    path = out / "grasp_epsilon.png"
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    paths.append(path)

    fig, ax = plt.subplots(figsize=(6.5, 4))
    names = {"used": "used (chord, else thesis)", "thesis": "thesis (to equilibrium)",
             "chord": "chord", "force": "endpoint force"}
    data = [[e for sc in scores for e in sc["normal_errors"][k]] for k in names]
    ax.boxplot([d if d else [math.nan] for d in data], showfliers=True)
    ax.set_xticks(range(1, len(names) + 1), list(names.values()), fontsize=8)
    ax.set_ylabel("normal error [deg]")
    ax.set_title("Contact normal errors per probe and arm (truth)")
    path = out / "grasp_normal_errors.png"
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    paths.append(path)
    return paths


def write_series(logs, out: Path) -> Path:
    """Each trial's 50 Hz time series (truth and software side) as trials/trial_NN.npz."""
    folder = out / "trials"
    folder.mkdir(parents=True, exist_ok=True)
    for i, log in enumerate(logs):
        arrays = {k: np.asarray(v) for k, v in log.samples.items() if k != "phase"}
        arrays["phase"] = np.asarray(log.samples["phase"], dtype=str)
        np.savez_compressed(folder / f"trial_{i:02d}.npz", **arrays)
    return folder


def write_reports(logs, scores, out: Path) -> list[Path]:
    table = out / "table_6_1.md"
    table.write_text(table_6_1(logs))
    return [table, write_csv(out / "trials.csv", scores), write_series(logs, out),
            *_plots(logs, scores, out)]
