"""What every experiment shares: its options, progress output and result format."""

from __future__ import annotations

import json
import math
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class ExperimentOptions:
    """Command-line options common to all experiments."""

    seed: int = 0
    trials: int | None = None
    jobs: int = 1
    json_path: Path | None = None
    plots_dir: Path | None = None
    quick: bool = False
    extra: tuple[str, ...] = ()


@dataclass
class ExperimentResult:
    """Metrics (written to JSON) and a summary table (printed)."""

    metrics: dict
    table_header: tuple[str, ...] = ()
    table_rows: list[tuple] = field(default_factory=list)
    artifacts: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


class Progress:
    """Progress lines on stderr, at most one every `min_interval_s` per task (plus the last)."""

    def __init__(self, stream=None, min_interval_s: float = 1.0):
        self._stream = stream or sys.stderr
        self._min_interval_s = min_interval_s
        self._last_print = 0.0
        self._start = time.monotonic()
        self._task_start: dict[str, tuple[float, int]] = {}

    def update(self, task: str, done: int, total: int, detail: str = "") -> None:
        now = time.monotonic()
        # A task's rate counts from its first report (a task restarted at 0 starts afresh).
        started, first_done = self._task_start.get(task, (now, done))
        if done < first_done:
            started, first_done = now, done
        self._task_start[task] = (started, first_done)
        if done < total and now - self._last_print < self._min_interval_s:
            return
        self._last_print = now
        elapsed = now - self._start
        rate_done = done - first_done
        eta = ((now - started) / rate_done * (total - done) if rate_done > 0
               else float("nan"))
        eta_text = f", eta {eta:.0f} s" if math.isfinite(eta) and done < total else ""
        suffix = f" {detail}" if detail else ""
        print(f"[{elapsed:7.1f} s] {task}: {done}/{total}{eta_text}{suffix}", file=self._stream,
              flush=True)

    def log(self, text: str) -> None:
        print(f"[{time.monotonic() - self._start:7.1f} s] {text}", file=self._stream, flush=True)


def numeric_overrides(items) -> dict:
    """FIELD=VALUE strings (an experiment's repeated override option) to a dict of numbers
    (a VALUE of commas: a tuple)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"expected FIELD=VALUE, got {item!r}")
        numbers = tuple(float(v) for v in value.split(","))
        out[name.strip()] = numbers if len(numbers) > 1 else numbers[0]
    return out


def format_table(header, rows) -> str:
    """A markdown table with columns padded to width."""
    if not header:
        return ""
    cells = [[_cell(v) for v in row] for row in rows]
    widths = [max(len(str(h)), *(len(r[i]) for r in cells)) if cells else len(str(h))
              for i, h in enumerate(header)]
    lines = ["| " + " | ".join(str(h).ljust(w) for h, w in zip(header, widths)) + " |",
             "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    lines += ["| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |" for r in cells]
    return "\n".join(lines)


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def finite_median(values) -> float:
    """The median of the finite values among `values` (None and NaN are samples that were
    not taken); NaN when none is left."""
    kept = [float(v) for v in values if v is not None and math.isfinite(v)]
    return statistics.median(kept) if kept else math.nan


def strict_json_value(value):
    """`value` with every non-finite float (a metric with no samples: NaN) as None, so the
    file is JSON that strict parsers read (json.dumps writes a bare NaN otherwise)."""
    if isinstance(value, dict):
        return {k: strict_json_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json_value(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: Path, name: str, seed: int, metrics: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    document = strict_json_value({"experiment": name, "seed": seed, "metrics": metrics})
    path.write_text(json.dumps(document, indent=2, allow_nan=False) + "\n")
