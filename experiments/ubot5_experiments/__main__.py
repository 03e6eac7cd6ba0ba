"""`scripts/experiment NAME [--seed N] [--trials K] [--jobs J] [--json FILE] [--plots DIR]
[--quick]`: runs one experiment, prints its table and writes its metrics JSON."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import time
from pathlib import Path

import ubot5_experiments
from ubot5_experiments.framework import ExperimentOptions, Progress, format_table, write_json

_NOT_EXPERIMENTS = {"framework", "__main__"}


def available() -> dict[str, object]:
    """Experiment modules by NAME."""
    found = {}
    for info in pkgutil.iter_modules(ubot5_experiments.__path__):
        if info.name in _NOT_EXPERIMENTS or info.name.startswith("_"):
            continue
        module = importlib.import_module(f"ubot5_experiments.{info.name}")
        if hasattr(module, "run") and hasattr(module, "NAME"):
            found[module.NAME] = module
    return found


def main(argv=None) -> int:
    experiments = available()
    parser = argparse.ArgumentParser(
        prog="scripts/experiment",
        description="Run one named experiment or benchmark of the uBot-5 stack.",
        epilog="experiments:\n" + "\n".join(f"  {n:20s} {m.DESCRIPTION}"
                                            for n, m in sorted(experiments.items())),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("name", choices=sorted(experiments), metavar="NAME")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the simulated robot and trials")
    parser.add_argument("--trials", type=int, default=None,
                        help="number of trials (experiment default)")
    parser.add_argument("--jobs", type=int, default=1, help="parallel jobs")
    parser.add_argument("--json", type=Path, default=None, help="write the metrics JSON here")
    parser.add_argument("--plots", type=Path, default=None, help="write plots and tables here")
    parser.add_argument("--quick", action="store_true", help="a short run (smoke test)")
    args, extra = parser.parse_known_args(argv)
    if args.jobs < 1 or (args.trials is not None and args.trials < 1):
        parser.error("--jobs and --trials must be >= 1")
    name = args.name
    json_path = args.json or Path("results") / f"{name}.json"
    plots_dir = args.plots or Path("results") / name
    options = ExperimentOptions(seed=args.seed, trials=args.trials, jobs=args.jobs,
                                json_path=json_path, plots_dir=plots_dir, quick=args.quick,
                                extra=tuple(extra))
    module = experiments[name]
    progress = Progress()
    progress.log(f"experiment {name} (seed {args.seed}{', quick' if args.quick else ''})")
    start = time.monotonic()
    result = module.run(options, progress)
    elapsed = time.monotonic() - start
    table = format_table(result.table_header, result.table_rows)
    if table:
        print(table)
    for note in result.notes:
        print(note)
    write_json(json_path, name, args.seed, result.metrics)
    print(f"\n{name}: {elapsed:.1f} s; metrics -> {json_path}")
    for artifact in result.artifacts:
        print(f"  wrote {artifact}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
