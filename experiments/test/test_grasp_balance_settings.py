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


@pytest.mark.parametrize("stiffness", [-1.0, math.nan, math.inf])
def test_a_negative_or_non_finite_null_space_hold_is_refused(stiffness):
    with pytest.raises(ValueError, match="null-space hold"):
        run_balancing_trial(0, SPEC, load_model="off", null_space_hold_nm_per_rad=stiffness)


def test_the_goal_moves_out_with_the_clearance():
    near, far = goal_center_xy_m(SPEC, 0.07), goal_center_xy_m(SPEC, 0.10)
    assert far[0] - near[0] == pytest.approx(0.03) and far[1] == near[1]
    with pytest.raises(ValueError):
        goal_center_xy_m(SPEC, 0.0)


def test_the_balancing_grasp_squeezes_within_37_deg_of_antipodal():
    from ubot5_experiments.grasp_balance_harness import BALANCE_RESIDUAL_THRESHOLD, balance_settings
    from ubot5_grasp.wrench_residual import epsilon

    assert balance_settings().residual_threshold == BALANCE_RESIDUAL_THRESHOLD
    assert balance_settings(residual_threshold=0.006).residual_threshold == 0.006
    within = epsilon(math.radians(90.0), math.radians(270.0 - 36.0))
    beyond = epsilon(math.radians(90.0), math.radians(270.0 - 38.0))
    assert within < BALANCE_RESIDUAL_THRESHOLD < beyond


def test_grasp_setting_overrides_keep_the_field_types_and_refuse_unknown_fields():
    from ubot5_experiments.grasp import _grasp_overrides

    out = _grasp_overrides(["squeeze_force_n=24", "max_probes=5"])
    assert out == {"squeeze_force_n": 24.0, "max_probes": 5}
    assert isinstance(out["max_probes"], int)
    for bad in (["push_reversal=1"], ["squeeze_force_n=1,2"], ["no_such_field=1"], ["x"]):
        with pytest.raises(ValueError):
            _grasp_overrides(bad)


@pytest.mark.parametrize("cap", [0.0, -1.0, math.nan])
def test_the_observed_load_model_refuses_a_bad_cap(cap):
    with pytest.raises(ValueError, match="cap"):
        run_balancing_trial(0, SPEC, load_model="observed", given_mass_kg=cap)


def test_the_observed_moment_becomes_a_mass_at_the_hands():
    from ubot5_experiments.grasp_balance_harness import _observed_mass_kg

    # The standard bucket's weight 0.27 m ahead of the axle.
    moment = 1.88 * 9.81 * 0.27
    assert _observed_mass_kg(moment, (0.27, 0.0, 0.5), 5.0) == pytest.approx(1.88)
    assert _observed_mass_kg(moment, (0.27, 0.0, 0.5), 1.0) == 1.0  # capped
    assert _observed_mass_kg(-moment, (0.27, 0.0, 0.5), 5.0) == 0.0  # lifts nothing
    assert _observed_mass_kg(moment, (0.02, 0.0, 0.5), 5.0) == 0.0  # no lever to tell by


def test_trial_ids_are_parsed_sorted_and_refused_when_malformed():
    from ubot5_experiments.grasp import _extra_args

    assert _extra_args(["--balance", "--trial-ids", "8, 2,5,2"]).trial_ids == [2, 5, 8]
    assert _extra_args(["--balance"]).trial_ids == []
    for bad in ("2,x", "-1"):
        with pytest.raises(SystemExit):
            _extra_args(["--balance", "--trial-ids", bad])


def test_the_lift_tuning_is_the_carry_tuning_with_the_speed_weighted():
    from ubot5_experiments.grasp_balance_harness import (
        LIFT_SPEED_TOLERANCE_M_S,
        carry_config,
        lift_config,
    )

    carry, lift = carry_config(0.1), lift_config(0.1)
    assert lift.speed_tolerance_m_s == LIFT_SPEED_TOLERANCE_M_S < carry.speed_tolerance_m_s
    assert lift.position_tolerance_m == carry.position_tolerance_m == 0.1
    assert lift.pitch_tolerance_rad == carry.pitch_tolerance_rad
    assert lift_config(None, 0.05).speed_tolerance_m_s == 0.05
    for bad in (0.0, -0.02, math.nan):
        with pytest.raises(ValueError, match="lift speed tolerance"):
            lift_config(0.1, bad)


def test_negative_lift_and_hold_tolerances_are_refused_and_zero_turns_them_off():
    from ubot5_experiments.grasp import _extra_args

    off = _extra_args(["--balance", "--lift-speed-tolerance-m-s", "0"])
    assert off.lift_speed_tolerance_m_s == 0
    assert _extra_args(["--balance", "--hold-yaw-tolerance-rad", "0"]).hold_yaw_tolerance_rad == 0
    for option in ("--lift-speed-tolerance-m-s", "--hold-yaw-tolerance-rad"):
        for bad in ("-0.01", "nan"):
            with pytest.raises(SystemExit):
                _extra_args(["--balance", option, bad])


def test_the_position_hold_holds_the_heading_too():
    from ubot5_driver.balance_controller import BalanceConfig
    from ubot5_experiments.grasp_balance_harness import HOLD_YAW_TOLERANCE_RAD, hold_config

    hold, driving = hold_config(), BalanceConfig()
    assert hold.yaw_tolerance_rad == HOLD_YAW_TOLERANCE_RAD < driving.yaw_tolerance_rad
    assert hold.position_tolerance_m < driving.position_tolerance_m
    assert hold_config(0.2).yaw_tolerance_rad == 0.2
    for bad in (0.0, -0.1, math.nan):
        with pytest.raises(ValueError, match="hold yaw tolerance"):
            hold_config(bad)
