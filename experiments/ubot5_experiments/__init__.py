"""Experiments and benchmarks of the uBot-5 stack, run by `scripts/experiment NAME`.

Each experiment is a module here with `NAME: str`, `DESCRIPTION: str` and
`run(options: ExperimentOptions, progress: Progress) -> ExperimentResult`. Evaluation code
may read the simulator's ground truth (to score); nodes under test never do.
"""
