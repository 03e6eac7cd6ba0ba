"""Tables like Tables 3.1-3.6 (markdown and CSV) and plots like Figures 3.4 and 3.5."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ubot5_experiments.force_accuracy.scoring import DIRECTIONS
from ubot5_experiments.framework import format_table


def write_csv(path: Path, samples: list[dict]) -> Path:
    keys = ["method", "load_n", "direction", "location", "fx_n", "fy_n", "fz_n", "magnitude_n",
            "altitude_error_deg", "azimuth_error_deg", "direction_error_deg"]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=keys, extrasaction="ignore")
        writer.writeheader()
        for s in samples:
            writer.writerow({k: (f"{s[k]:.4f}" if isinstance(s[k], float) else s[k])
                             for k in keys})
    return path


def _cells(samples, method, load, key, fmt):
    by = {(s["location"], s["direction"]): s[key] for s in samples
          if s["method"] == method and s["load_n"] == load}
    locations = sorted({loc for loc, _ in by})
    rows = []
    for loc in locations:
        rows.append([loc] + [fmt(by[(loc, d)]) if (loc, d) in by else "-" for d in DIRECTIONS])
    values = {d: np.array([by[(loc, d)] for loc in locations if (loc, d) in by])
              for d in DIRECTIONS}
    return rows, values


def markdown_tables(samples: list[dict], methods, loads) -> str:
    """Per method and load: computed magnitudes (Tables 3.1/3.3/3.5) and altitude/azimuth
    errors (Tables 3.2/3.4/3.6) per grid location and direction, with mean/median/std."""
    out = []
    for method in methods:
        for load in loads:
            rows, values = _cells(samples, method, load, "magnitude_n", lambda v: f"{v:.2f}")
            for name, fn in (("mean", np.mean), ("median", np.median), ("std", np.std)):
                rows.append([name] + [f"{fn(values[d]):.2f}" if values[d].size else "-"
                                      for d in DIRECTIONS])
            out.append(f"### {method}: computed magnitude [N], {load:g} N reference\n\n"
                       + format_table(("location", *DIRECTIONS), rows))
            alt = _cells(samples, method, load, "altitude_error_deg", lambda v: f"{v:+.1f}")[0]
            az = _cells(samples, method, load, "azimuth_error_deg", lambda v: f"{v:+.1f}")[0]
            rows = [[a[0]] + [f"{p} / {t}" for p, t in zip(a[1:], b[1:])]
                    for a, b in zip(alt, az)]
            out.append(f"### {method}: altitude / azimuth error [deg], {load:g} N reference\n\n"
                       + format_table(("location", *DIRECTIONS), rows))
    return "\n\n".join(out) + "\n"


def plots(samples: list[dict], methods, loads, out_dir: Path) -> list[Path]:
    """Figure 3.4-like magnitude errors and Figure 3.5-like direction errors per location."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for key, ylabel, name in (("magnitude_error_n", "computed - reference magnitude [N]",
                               "magnitude_errors.png"),
                              ("direction_error_deg", "direction error [deg]",
                               "direction_errors.png")):
        fig, axes = plt.subplots(len(loads), len(methods), figsize=(6 * len(methods),
                                                                    2.8 * len(loads)),
                                 squeeze=False, sharex=True)
        for c, method in enumerate(methods):
            for r, load in enumerate(loads):
                ax = axes[r][c]
                for k, d in enumerate(DIRECTIONS):
                    pts = [(s["location"], s[key]) for s in samples if s["method"] == method
                           and s["load_n"] == load and s["direction"] == d]
                    if pts:
                        x, y = np.array(pts).T
                        ax.plot(x + (k - 2.5) * 0.1, y, "o", ms=3, label=d)
                ax.axhline(0.0, color="k", lw=0.5)
                ax.set_title(f"{method}, {load:g} N", fontsize=9)
                ax.set_ylabel(ylabel, fontsize=8)
                if key == "direction_error_deg":
                    ax.set_ylim(0, max(5.0, ax.get_ylim()[1]))
        axes[-1][0].set_xlabel("grid location")
        axes[-1][-1].set_xlabel("grid location")
        axes[0][-1].legend(fontsize=7, ncol=3)
        fig.tight_layout()
        path = out_dir / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
