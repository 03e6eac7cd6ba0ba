"""The balancing grasp trial's settings are checked before any simulation starts."""

import math

import pytest
from ubot5_experiments.grasp_balance_harness import goal_center_xy_m, run_balancing_trial
from ubot5_experiments.grasp_harness import BucketSpec

SPEC = BucketSpec(diameter_m=0.2032, mass_kg=1.88, friction=0.8, offset_xy_m=(0.0, 0.0))


@pytest.mark.parametrize("mass", [None, 0.0, -1.0, math.nan])
def test_the_given_load_model_needs_a_positive_mass(mass):
    with pytest.raises(ValueError, match="mass"):
        run_balancing_trial(0, SPEC, load_model="given", given_mass_kg=mass)


def test_an_unknown_load_model_is_refused():
    with pytest.raises(ValueError, match="load_model"):
        run_balancing_trial(0, SPEC, load_model="guess")


def test_the_goal_moves_out_with_the_clearance():
    near, far = goal_center_xy_m(SPEC, 0.07), goal_center_xy_m(SPEC, 0.10)
    assert far[0] - near[0] == pytest.approx(0.03) and far[1] == near[1]
    with pytest.raises(ValueError):
        goal_center_xy_m(SPEC, 0.0)
