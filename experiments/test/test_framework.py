"""The experiment framework: the metrics file and its helpers."""

import json
import math

import numpy as np
from ubot5_experiments.framework import finite_median, write_json


def test_metrics_json_is_strict_with_non_finite_metrics_as_null(tmp_path):
    path = tmp_path / "metrics.json"
    write_json(path, "grasp", 3, {"median_drive_m": math.nan, "peak_n": np.float64(2.5),
                                  "per_trial": [1.0, math.inf], "nested": {"x": -math.inf}})
    document = json.loads(path.read_text(), parse_constant=lambda c: (_ for _ in ()).throw(
        ValueError(f"non-strict JSON constant {c}")))
    assert document == {"experiment": "grasp", "seed": 3,
                        "metrics": {"median_drive_m": None, "peak_n": 2.5,
                                    "per_trial": [1.0, None], "nested": {"x": None}}}


def test_finite_median_leaves_out_samples_not_taken():
    assert finite_median([3.0, None, 1.0, math.nan, 2.0]) == 2.0
    assert finite_median([1, 2]) == 1.5
    assert math.isnan(finite_median([]))
    assert math.isnan(finite_median([None, math.nan]))
