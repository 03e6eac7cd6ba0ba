"""`scripts/experiment wall_end_coverage --quick`: every case counted (the placement searches
too), the picture written."""

from ubot5_experiments import wall_end_coverage
from ubot5_experiments.framework import ExperimentOptions, Progress


def test_quick_run_counts_every_case_and_saves_the_picture(tmp_path):
    options = ExperimentOptions(quick=True, plots_dir=tmp_path)
    result = wall_end_coverage.run(options, Progress(min_interval_s=60.0))
    cases = result.metrics["cases"]
    assert len(cases) == len(result.table_rows) == 7 + 1 + len(wall_end_coverage.WHAT_IF_RADII_M)
    assert all(c["encounters"] > 100 for c in cases.values())
    configured = cases["bumper posture (configured)"]
    assert configured["sphere_centre_x_m"] > 0.1 and configured["sphere_centre_abs_y_m"] > 0.1
    assert result.metrics["best_body_first_fraction"] <= configured["body_first_fraction"]
    widest = max(cases.values(), key=lambda c: c["sphere_radius_m"])
    assert widest["sphere_radius_m"] == max(wall_end_coverage.WHAT_IF_RADII_M)
    assert widest["body_first"] < configured["body_first"]
    assert (tmp_path / "body_first_by_angle.png").stat().st_size > 10_000
