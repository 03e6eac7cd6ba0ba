"""Current-sense channels: gain error and offset, noise, 12-bit ADC, thermal drift."""

import dataclasses

import numpy as np
import pytest
from ubot5_description.actuators import load_actuator_table
from ubot5_sim.current_sensing import ADC_MAX_CODE, ADC_MIN_CODE, CurrentSenseBank
from ubot5_sim.hardware_truth import draw_hardware_truth

DT_S = 1.0 / 2000.0
STEP_CURRENT_A = 1.5


@pytest.fixture(scope="module")
def table():
    return load_actuator_table()


@pytest.fixture(scope="module")
def truth(table):
    return draw_hardware_truth(11, table)


def bank(truth, table, seed=0):
    return CurrentSenseBank(truth, table, np.random.default_rng(seed))


def heat(sense, current_a, duration_s, dt_s=DT_S):
    current = np.broadcast_to(np.asarray(current_a, dtype=float), sense.drift_fraction.shape)
    for _ in range(round(duration_s / dt_s)):
        sense.update_thermal(current, dt_s)


def uncapped_at_step(truth):
    """Channels whose drift after a 1.5 A step stays below the full-range cap."""
    settled = truth.sense_drift_fraction_per_a2 * STEP_CURRENT_A**2
    return settled < truth.sense_drift_max_fraction


def test_mismatched_joint_order_is_rejected(truth, table):
    with pytest.raises(ValueError, match="different joints"):
        CurrentSenseBank(truth.subset(table.joint_names[::-1]), table,
                         np.random.default_rng(0))


def test_readings_are_quantised_to_the_adc_lsb(truth, table):
    sense = bank(truth, table)
    lsb = table.adc_lsb_a
    assert lsb == pytest.approx(0.0016)
    readings = np.array([sense.read(np.full(len(table.joint_names), i))
                         for i in np.linspace(-1.0, 1.0, 2001)])
    codes = readings / lsb
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-9)
    steps = np.diff(np.unique(np.round(codes[:, 3])))
    assert steps.min() == 1  # consecutive ADC codes do occur: the step is one LSB, not more


def test_mean_reading_is_gain_times_current_plus_offset(truth, table):
    sense = bank(truth, table)
    current = np.linspace(-1.2, 1.2, len(table.joint_names))
    mean = np.mean([sense.read(current) for _ in range(20000)], axis=0)
    expected = truth.sense_gain_factor * current + truth.sense_offset_a
    np.testing.assert_allclose(mean, expected, atol=1e-4)
    assert np.max(np.abs(mean - current)) > 0.05  # the gain error is really there


def test_noise_std_is_the_configured_one(truth, table):
    sense = bank(truth, table)
    current = np.full(len(table.joint_names), 0.5)
    readings = np.array([sense.read(current) for _ in range(40000)])
    quantisation_var = table.adc_lsb_a**2 / 12
    expected = np.sqrt(truth.sense_noise_std_a**2 + quantisation_var)
    np.testing.assert_allclose(readings.std(axis=0), expected, rtol=0.05)
    assert np.all((truth.sense_noise_std_a >= 0.003) & (truth.sense_noise_std_a <= 0.005))


def test_readings_clip_to_the_adc_range(truth, table):
    sense = bank(truth, table)
    n = len(table.joint_names)
    np.testing.assert_allclose(sense.read(np.full(n, 10.0)), ADC_MAX_CODE * table.adc_lsb_a)
    np.testing.assert_allclose(sense.read(np.full(n, -10.0)), ADC_MIN_CODE * table.adc_lsb_a)
    assert ADC_MAX_CODE - ADC_MIN_CODE + 1 == 4096


def test_same_rng_seed_same_noise(truth, table):
    current = np.full(len(table.joint_names), 0.3)
    a = [bank(truth, table, seed=5).read(current) for _ in range(3)]
    b = [bank(truth, table, seed=6).read(current) for _ in range(3)]
    np.testing.assert_array_equal(a[0], a[1])
    assert np.any(a[0] != b[0])


def test_drift_rises_about_200_ma_within_seconds_and_settles_by_30_s(truth, table):
    sense = bank(truth, table)
    uncapped = uncapped_at_step(truth)
    assert uncapped.sum() >= 5
    heat(sense, STEP_CURRENT_A, 1.0)
    after_1_s = sense.drift_a
    heat(sense, STEP_CURRENT_A, 9.0)
    after_10_s = sense.drift_a
    heat(sense, STEP_CURRENT_A, 20.0)
    after_30_s = sense.drift_a
    heat(sense, STEP_CURRENT_A, 90.0)
    final = sense.drift_a
    assert np.all(after_1_s[uncapped] < 0.1)  # not instantaneous
    assert np.all((after_10_s[uncapped] > 0.15) & (after_10_s[uncapped] < 0.25))
    assert np.all(after_30_s >= 0.9 * final)
    assert np.all(final - after_30_s < 2 * table.adc_lsb_a)
    assert np.all(final[~uncapped] > 0.05)  # capped channels still drift, less


def test_drift_shows_in_the_readings_with_the_current_sign(truth, table):
    quiet = dataclasses.replace(truth, sense_noise_std_a=np.zeros(len(table.joint_names)))
    sense = bank(quiet, table)
    current = np.where(np.arange(len(table.joint_names)) % 2 == 0, STEP_CURRENT_A,
                       -STEP_CURRENT_A)
    cold = sense.read(current)
    heat(sense, current, 30.0)
    hot = sense.read(current)
    np.testing.assert_allclose(hot - cold, sense.drift_a, atol=table.adc_lsb_a)
    assert np.all(np.abs(hot) > np.abs(cold) + 0.05)  # the magnitude grows, either sign


def test_drift_cools_back_when_the_current_drops(truth, table):
    sense = bank(truth, table)
    heat(sense, STEP_CURRENT_A, 30.0)
    hot = sense.drift_fraction
    heat(sense, 0.0, 30.0)
    assert np.all(sense.drift_fraction < 0.05 * hot)
    np.testing.assert_array_equal(sense.drift_a, 0.0)  # no current, no drift in the reading
    sense.update_thermal(np.full(len(table.joint_names), STEP_CURRENT_A), DT_S)
    assert np.all(sense.drift_a < 0.05 * STEP_CURRENT_A * truth.sense_gain_factor * hot + 1e-6)


def test_gain_with_drift_stays_within_full_range_tolerance(table):
    for seed in range(10):
        truth = draw_hardware_truth(seed, table)
        sense = bank(truth, table)
        heat(sense, 3.0, 60.0, dt_s=0.01)
        total_gain = truth.sense_gain_factor * (1 + sense.drift_fraction)
        assert np.all(total_gain <= 1 + table.current_sense_tolerance_full_range + 1e-12)
        assert np.all(total_gain >= 1 - table.current_sense_tolerance_full_range)
        assert np.any(np.isclose(total_gain, 1 + table.current_sense_tolerance_full_range))


def test_thermal_update_is_exact_for_any_step_size(truth, table):
    fine, coarse = bank(truth, table), bank(truth, table)
    heat(fine, 0.8, 7.0, dt_s=DT_S)
    heat(coarse, 0.8, 7.0, dt_s=3.5)
    np.testing.assert_allclose(fine.drift_fraction, coarse.drift_fraction, rtol=1e-9)
    with pytest.raises(ValueError, match="dt_s"):
        fine.update_thermal(np.zeros(len(table.joint_names)), 0.0)


def test_reset_cools_the_channels(truth, table):
    sense = bank(truth, table)
    heat(sense, STEP_CURRENT_A, 10.0, dt_s=0.01)
    assert np.all(sense.drift_fraction > 0)
    sense.reset()
    np.testing.assert_array_equal(sense.drift_fraction, 0.0)
    np.testing.assert_array_equal(sense.drift_a, 0.0)
