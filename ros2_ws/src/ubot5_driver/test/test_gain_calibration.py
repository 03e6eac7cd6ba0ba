"""Gain calibration: Figure 2.1 slopes and breakaway identification from synthetic data."""

import numpy as np
import pytest
from ubot5_description.joint_torque_gains import GainsFileError, load_gains
from ubot5_driver.gain_calibration import (
    GainCalibrationError,
    fit_breakaway,
    fit_gain,
    save_gains,
)


@pytest.mark.parametrize("true_gain", [0.8, 1.0, 1.3])
def test_fit_recovers_known_gains_from_noisy_data_with_outliers(true_gain):
    rng = np.random.default_rng(42)
    applied = np.repeat(np.linspace(0.2, 3.0, 15), 3)  # N m
    computed = applied / true_gain + rng.normal(0.0, 0.02, applied.size)
    computed[[4, 20, 33]] += [0.8, -0.6, 1.0]  # stiction-held or misread samples
    fit = fit_gain(computed, applied)
    assert fit.gain == pytest.approx(true_gain, rel=0.01)
    assert fit.samples == applied.size
    assert fit.outliers >= 3
    assert fit.r_squared > 0.95
    assert fit.residual_rms_nm < 0.04
    plain = fit_gain(computed, applied, robust=False)
    assert abs(plain.gain - true_gain) > abs(fit.gain - true_gain)


def test_fit_rejects_bad_data():
    with pytest.raises(GainCalibrationError):
        fit_gain([1.0], [1.0])
    with pytest.raises(GainCalibrationError):
        fit_gain([1.0, np.nan], [1.0, 2.0])
    with pytest.raises(GainCalibrationError):
        fit_gain([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(GainCalibrationError):
        fit_gain([-1.0, -2.0], [1.0, 2.0])


def test_breakaway_fit_identifies_scale_efficiency_and_stiction():
    k, eta, scale, friction = 3.34, 0.65, 1.0 / 1.12, 0.9  # scale: true / measured current
    rng = np.random.default_rng(1)
    load = np.array([1.2, 1.8, 2.5, 3.0, -1.5, -2.2, 0.3])
    tau_plus = np.where(load + friction > 0, (load + friction) / eta, eta * (load + friction))
    tau_minus = np.where(load - friction > 0, eta * (load - friction), (load - friction) / eta)
    i_plus = tau_plus / (k * scale) + rng.normal(0, 0.003, load.size)
    i_minus = tau_minus / (k * scale) + rng.normal(0, 0.003, load.size)
    fit = fit_breakaway(load, i_plus, i_minus, k, nominal_efficiency=0.7)
    assert fit.efficiency == pytest.approx(eta, abs=0.01)
    assert fit.current_scale == pytest.approx(scale, rel=0.01)
    assert fit.stiction_nm == pytest.approx(friction, abs=0.03)
    assert fit.gain == pytest.approx(scale * 0.7 / eta, rel=0.02)
    assert fit.r_squared > 0.99
    with pytest.raises(GainCalibrationError):  # only friction-dominated loads: no back-drive
        fit_breakaway([0.1, 0.2], [0.5, 0.6], [-0.5, -0.4], k)


def test_gains_file_round_trip(tmp_path):
    fit = fit_gain([0.9, 1.8, 2.7], [1.0, 2.0, 3.0])
    path = save_gains(tmp_path / "g.yaml", {"right_arm_tilt_joint": fit,
                                            "right_arm_pan_joint": {"gain": 1.2}},
                      produced_by="unit test")
    gains = load_gains(path)
    assert gains["right_arm_tilt_joint"]["gain"] == pytest.approx(1 / 0.9)
    assert gains["right_arm_tilt_joint"]["method"] == "figure_2_1_slope"
    assert gains["right_arm_pan_joint"]["gain"] == 1.2
    (tmp_path / "bad.yaml").write_text("joint_torque_gains: {joints: {a: {gain: -1}}}")
    with pytest.raises(GainsFileError):
        load_gains(tmp_path / "bad.yaml")
    with pytest.raises(GainsFileError):
        load_gains(tmp_path / "missing.yaml")


def test_default_gains_file_is_a_plausible_calibration():
    """The committed file: the calibration of the default simulated robot (seed 0)."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "config" / "joint_torque_gains.yaml"
    gains = load_gains(path)
    assert len(gains) == 8
    for joint, entry in gains.items():
        assert 0.7 < entry["gain"] < 1.5, joint
        assert 0.4 < entry["efficiency"] <= 1.0, joint
        assert entry["r_squared"] > 0.99, joint
    assert "calibrate_gains" in path.read_text()
