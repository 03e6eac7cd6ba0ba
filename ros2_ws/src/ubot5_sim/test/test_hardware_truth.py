"""The private hardware truth: per-seed robots within the datasheet tolerances and the
project's friction and efficiency ranges."""

import copy

import numpy as np
import pytest
from ubot5_description.actuators import load_actuator_table
from ubot5_sim.hardware_truth import (
    HardwareTruthError,
    draw_hardware_truth,
    load_truth_config,
)

SEEDS = range(20)
ARM_LENGTH_M = 0.40  # tilt axis to end-effector centre, arm stretched (URDF: 0.22 + 0.18)


@pytest.fixture(scope="module")
def table():
    return load_actuator_table()


@pytest.fixture(scope="module")
def config():
    return load_truth_config()


def kind_mask(table, kind):
    return np.array([kind in name.split("_") for name in table.joint_names])


def test_default_config_is_found_beside_the_package(config):
    assert set(config) >= {"current_sense", "efficiency", "friction"}


def test_unreadable_config_is_rejected(tmp_path):
    with pytest.raises(HardwareTruthError, match="cannot read"):
        load_truth_config(tmp_path / "missing.yaml")


def test_missing_value_is_rejected(table, config):
    broken = copy.deepcopy(config)
    del broken["friction"]["kinds"]["elbow"]
    with pytest.raises(HardwareTruthError, match="elbow"):
        draw_hardware_truth(0, table, broken)


def test_inverted_range_is_rejected(table, config):
    broken = copy.deepcopy(config)
    broken["efficiency"]["belt"] = [0.6, 0.5]
    with pytest.raises(HardwareTruthError, match="efficiency.belt"):
        draw_hardware_truth(0, table, broken)


def test_same_seed_same_robot_other_seed_other_robot(table, config):
    a, b, c = (draw_hardware_truth(s, table, config) for s in (7, 7, 8))
    for name in ("sense_gain_factor", "sense_offset_a", "efficiency_true", "stiction_nm",
                 "sense_drift_time_constant_s"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert np.all(getattr(a, name) != getattr(c, name)), name


def test_arrays_follow_the_table_and_are_read_only(table, config):
    truth = draw_hardware_truth(0, table, config)
    assert truth.joint_names == table.joint_names
    assert truth.stiction_nm.shape == (len(table.joint_names),)
    with pytest.raises(ValueError):
        truth.stiction_nm[0] = 0.0


def test_gain_errors_within_25c_tolerance_and_use_it(table, config):
    bound = table.current_sense_tolerance_25c * (1 + table.sense_resistor_tolerance)
    errors = np.concatenate(
        [draw_hardware_truth(s, table, config).sense_gain_factor - 1 for s in SEEDS])
    assert bound == pytest.approx(0.138 * 1.01)
    assert np.all(np.abs(errors) <= bound)
    assert errors.max() > 0.8 * bound and errors.min() < -0.8 * bound
    assert len(np.unique(errors)) == len(errors)  # one error per channel and robot


def test_offsets_and_noise_within_configured_ranges(table, config):
    lo_off, hi_off = config["current_sense"]["offset_a"]
    lo_noise, hi_noise = config["current_sense"]["noise_std_a"]
    for seed in SEEDS:
        truth = draw_hardware_truth(seed, table, config)
        assert np.all((truth.sense_offset_a >= lo_off) & (truth.sense_offset_a <= hi_off))
        assert np.all((truth.sense_noise_std_a >= lo_noise) &
                      (truth.sense_noise_std_a <= hi_noise))
    assert 0.002 <= lo_noise <= hi_noise <= 0.006  # a few mA RMS, a few LSB
    assert max(abs(lo_off), abs(hi_off)) <= 0.01


def test_drift_cap_keeps_gain_within_full_range_tolerance(table, config):
    for seed in SEEDS:
        truth = draw_hardware_truth(seed, table, config)
        hottest_gain = truth.sense_gain_factor * (1 + truth.sense_drift_max_fraction)
        np.testing.assert_allclose(hottest_gain, 1 + table.current_sense_tolerance_full_range)
        assert np.all(truth.sense_drift_max_fraction > 0)


def test_true_efficiency_below_nominal_and_belts_lossier_than_cables(table, config):
    nominal = table.gearhead_efficiency
    belt = np.array([t == "belt" for t in table.transmission])
    cable = np.array([t == "cable" for t in table.transmission])
    gear = np.array([t == "gear" for t in table.transmission])
    assert belt[[table.index(n) for n in ("left_arm_pan_joint", "right_arm_twist_joint",
                                          "trunk_joint")]].all()
    for seed in SEEDS:
        eta = draw_hardware_truth(seed, table, config).efficiency_true
        assert np.all(eta < nominal)
        assert np.all(eta[cable] > nominal[cable] - 0.07)  # cable: only a few % lossier
        assert eta[belt].max() <= eta[cable].min() - 0.10
        assert eta[belt].max() <= 0.9 * eta[cable].min()
        assert eta[belt].max() < eta[gear].min()
    assert np.mean(config["efficiency"]["gear"]) < np.mean(config["efficiency"]["cable"])


def test_stiction_needs_about_3_n_at_the_end_effector(table, config):
    tilt = kind_mask(table, "tilt")
    stiction = np.array([draw_hardware_truth(s, table, config).stiction_nm for s in SEEDS])
    endpoint_force_n = stiction[:, tilt] / ARM_LENGTH_M
    assert np.all((endpoint_force_n > 1.8) & (endpoint_force_n < 3.5))
    for kind, (low, high) in {"tilt": (0.8, 1.1), "pan": (0.6, 0.9), "twist": (0.3, 0.45),
                              "elbow": (0.4, 0.6)}.items():
        values = stiction[:, kind_mask(table, kind)]
        assert np.all((values >= low) & (values <= high)), kind
        assert values.max() - values.min() > 0.5 * (high - low), kind


def test_coulomb_is_a_fraction_of_stiction_and_viscous_positive(table, config):
    for seed in SEEDS:
        truth = draw_hardware_truth(seed, table, config)
        fraction = truth.coulomb_nm / truth.stiction_nm
        assert np.all((fraction >= 0.6) & (fraction <= 0.8))
        assert np.all(truth.viscous_nm_s_per_rad > 0)
        assert np.all(truth.stiction_nm[kind_mask(table, "wheel")] < 0.2)


def test_subset_reorders_every_array(table, config):
    truth = draw_hardware_truth(3, table, config)
    names = ("right_arm_elbow_joint", "left_wheel_joint")
    part = truth.subset(names)
    assert part.joint_names == names
    idx = [table.index(n) for n in names]
    np.testing.assert_array_equal(part.coulomb_nm, truth.coulomb_nm[idx])
    np.testing.assert_array_equal(part.sense_gain_factor, truth.sense_gain_factor[idx])
    with pytest.raises(HardwareTruthError):
        truth.subset(["no_such_joint"])
