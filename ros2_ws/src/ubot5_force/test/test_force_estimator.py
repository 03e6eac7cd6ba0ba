"""ForceEstimator core: pinv maps, synthetic arms, moved-after-tare, damping, bad input."""

import math

import numpy as np
import pytest
from ubot5_force.arm_model import ArmModel, arm_joint_names
from ubot5_force.force_estimator import (
    EstimatorConfig,
    ForceEstimator,
    ForceEstimatorError,
    force_maps,
    load_joint_gains,
)

NAMES = ["left_wheel_joint", "right_wheel_joint", "trunk_joint"] + list(
    arm_joint_names("left") + arm_joint_names("right"))
Q0 = np.array([0.0, 0.0, 0.0, 0.3, 0.1, 0.0, 0.2, 0.3, 0.1, 0.0, 0.2])
Q1 = np.array([0.0, 0.0, 0.0, 0.7, 0.3, -0.2, -0.4, 0.7, 0.3, -0.2, -0.4])


@pytest.fixture(scope="module")
def model():
    return ArmModel()


def _currents(est, model, q, forces=None, offset_a=0.0):
    """Motor currents that hold posture q against gravity and external forces (2 x 3):
    tau_motor = g(q) - J^T f  (f = force on the end-effector)."""
    forces = np.zeros((2, 3)) if forces is None else forces
    model.update(NAMES, q)
    jac = model.jacobians_base().copy()
    g = model.gravity_torques_stack()
    tau = g - np.einsum("kij,ki->kj", jac, forces)
    cur = np.zeros(len(NAMES))
    cur[3:] = (tau / est.torque_per_amp).ravel() + offset_a
    return cur


def test_force_map_equals_pinv_on_known_jacobians():
    rng = np.random.default_rng(0)
    jac = rng.normal(size=(2, 3, 4))
    p, _, lam = force_maps(jac.copy(), 1e-3, 0.02)
    expected = np.stack([np.linalg.pinv(j.T) for j in jac])
    np.testing.assert_allclose(p, expected, atol=1e-10)
    assert (lam == 0).all()
    plain, _, _ = force_maps(jac.copy(), 1e-3, 0.02, plain=True)
    np.testing.assert_allclose(plain, expected, atol=1e-10)
    # a simple known case: J = [I 0] -> f = first three torques
    eye = np.zeros((1, 3, 4))
    eye[0, :, :3] = np.eye(3)
    p, _, _ = force_maps(eye, 1e-3, 0.02)
    np.testing.assert_allclose(p[0] @ np.array([1.0, 2.0, 3.0, 4.0]), [1.0, 2.0, 3.0])


def test_damping_bounded_near_singularity():
    eps, lam_max = 0.04, 0.02
    bound = max(1.0 / eps, eps / lam_max ** 2)  # N per N m, see the module docstring
    u, _ = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))
    v, _ = np.linalg.qr(np.random.default_rng(2).normal(size=(4, 4)))
    for sigma in (0.0, 1e-6, 1e-4, 1e-3, 0.01, 0.03, 0.039, 0.05):
        s = np.zeros((3, 4))
        s[0, 0], s[1, 1], s[2, 2] = 0.3, 0.2, sigma
        jac = (u @ s @ v.T)[None]
        p, smin, lam = force_maps(jac.copy(), eps, lam_max)
        gain = np.linalg.svd(p[0], compute_uv=False).max()
        assert np.isfinite(p).all()
        assert gain <= bound * (1 + 1e-9), (sigma, gain)
        if sigma >= eps:
            assert lam[0] == 0.0
        else:
            assert lam[0] > 0.0 or sigma == eps
    # the plain pinv blows up where the damped map does not
    s = np.zeros((3, 4))
    s[0, 0], s[1, 1], s[2, 2] = 0.3, 0.2, 1e-6
    plain, _, _ = force_maps((u @ s @ v.T)[None], eps, lam_max, plain=True)
    assert np.linalg.svd(plain[0], compute_uv=False).max() > 1e5


@pytest.mark.parametrize("method", ["project", "baseline"])
def test_synthetic_arm_recovers_force(model, method):
    est = ForceEstimator(EstimatorConfig(method=method), model=model)
    est.update(0.0, NAMES, Q0, _currents(est, model, Q0, offset_a=0.01))  # self-tare
    forces = np.array([[1.0, -2.0, 3.0], [-4.0, 0.5, -8.0]])
    out = est.update(0.002, NAMES, Q0, _currents(est, model, Q0, forces, offset_a=0.01))
    assert out.valid.all()
    np.testing.assert_allclose(out.force_n, forces, atol=1e-9)


def test_moved_after_tare_reads_zero_with_project_not_baseline(model):
    results = {}
    for method in ("project", "baseline"):
        est = ForceEstimator(EstimatorConfig(method=method), model=model)
        est.update(0.0, NAMES, Q0, _currents(est, model, Q0))
        out = est.update(0.002, NAMES, Q1, _currents(est, model, Q1))
        results[method] = np.linalg.norm(out.force_n, axis=1)
    assert results["project"].max() < 1e-9
    assert results["baseline"].min() > 0.5  # gravity change read as force


def test_tare_from_driver_and_gravity_at_tare_posture(model):
    est = ForceEstimator(model=model, config=EstimatorConfig(auto_tare=False))
    cur0 = _currents(est, model, Q0)
    out = est.update(0.0, NAMES, Q1, _currents(est, model, Q1))
    assert not out.valid.any() and not out.force_n.any()
    est.tare("right", NAMES, Q0, currents_a=cur0, stamp_s=0.0)
    forces = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, -3.0]])
    out = est.update(0.004, NAMES, Q1, _currents(est, model, Q1, forces))
    assert list(out.valid) == [False, True]
    np.testing.assert_allclose(out.force_n[1], forces[1], atol=1e-9)


def test_filter_and_dead_band(model):
    est = ForceEstimator(EstimatorConfig(filter_cutoff_hz=5.0, dead_band_n=0.5), model=model)
    est.update(0.0, NAMES, Q0, _currents(est, model, Q0))
    small = np.array([[0.3, 0.0, 0.0], [0.0, 0.0, 0.0]])
    out = est.update(0.002, NAMES, Q0, _currents(est, model, Q0, small))
    assert not out.force_n.any()  # dead-band
    step = np.array([[0.0, 0.0, -4.0], [0.0, 0.0, 0.0]])
    cur = _currents(est, model, Q0, step)
    out = est.update(0.004, NAMES, Q0, cur)
    np.testing.assert_allclose(out.force_n, step, atol=1e-9)
    assert abs(out.force_filtered_n[0, 2]) < 0.5  # first-order lag
    t = 0.004
    for _ in range(500):  # 1 s = 31 time constants
        t += 0.002
        out = est.update(t, NAMES, Q0, cur)
    np.testing.assert_allclose(out.force_filtered_n, step, atol=1e-6)
    # one time constant after a step: 1 - 1/e of it
    est2 = ForceEstimator(EstimatorConfig(filter_cutoff_hz=5.0), model=model)
    est2.update(0.0, NAMES, Q0, _currents(est2, model, Q0))
    tau_c = 1.0 / (2 * math.pi * 5.0)
    n = int(round(tau_c / 0.001))
    for i in range(1, n + 1):
        out = est2.update(i * 0.001, NAMES, Q0, cur)
    expected = -4.0 * (1 - math.exp(-(n - 1) * 0.001 / tau_c))  # the first sample jumps 0
    assert abs(out.force_filtered_n[0, 2] - expected) < 0.05


def test_current_offset_correction(model):
    est = ForceEstimator(model=model)
    est.update(0.0, NAMES, Q0, _currents(est, model, Q0))
    drifted = _currents(est, model, Q0)
    drifted[3:7] += 0.2  # left-arm H-bridges warmed up
    out = est.update(0.002, NAMES, Q0, drifted)
    assert np.linalg.norm(out.force_n[0]) > 1.0
    est.set_current_offset_correction("left", [0.2] * 4)
    out = est.update(0.004, NAMES, Q0, drifted)
    assert np.linalg.norm(out.force_n[0]) < 1e-9


def test_bad_input_raises_and_state_survives(model):
    est = ForceEstimator(model=model)
    cur = _currents(est, model, Q0)
    est.update(0.0, NAMES, Q0, cur)
    bad_pos = Q0.copy()
    bad_pos[5] = float("nan")
    bad_cur = cur.copy()
    bad_cur[9] = float("inf")
    cases = [
        dict(positions_rad=bad_pos, currents_a=cur),
        dict(positions_rad=Q0, currents_a=bad_cur),
        dict(positions_rad=Q0[:-1], currents_a=cur),
        dict(positions_rad=Q0, currents_a=cur[:-1]),
        dict(positions_rad=Q0, currents_a=cur, joint_names=NAMES[:-1] + ["nope_joint"]),
        dict(positions_rad=Q0[3:], currents_a=cur[3:], joint_names=NAMES[3:]),  # no trunk
        dict(positions_rad=Q0, currents_a=None),
        dict(positions_rad=["a"] * 11, currents_a=cur),
    ]
    for case in cases:
        kwargs = dict(joint_names=NAMES)
        kwargs.update(case)
        with pytest.raises(ForceEstimatorError):
            est.update(0.002, **kwargs)
    with pytest.raises(ForceEstimatorError):  # stale
        est.update(0.002, NAMES, Q0, cur, now_s=0.1)
    with pytest.raises(ForceEstimatorError):
        est.set_current_offset_correction("left", [0.0] * 3)
    with pytest.raises(ForceEstimatorError):
        EstimatorConfig(method="magic").validate()
    out = est.update(0.004, NAMES, Q0, cur, now_s=0.01)
    assert np.isfinite(out.force_n).all() and np.abs(out.force_n).max() < 1e-9


def test_current_names_in_another_order(model):
    est = ForceEstimator(model=model)
    cur = _currents(est, model, Q0)
    est.update(0.0, NAMES, Q0, cur)
    forces = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 2.0]])
    cur = _currents(est, model, Q0, forces)
    order = np.arange(len(NAMES))[::-1]
    out = est.update(0.002, NAMES, Q0, cur[order], current_names=[NAMES[i] for i in order])
    np.testing.assert_allclose(out.force_n, forces, atol=1e-9)


def test_gains_file(tmp_path, model):
    path = tmp_path / "joint_torque_gains.yaml"  # ubot5_driver's gain_calibration format
    path.write_text(
        "joint_torque_gains:\n  produced_by: test\n  nominal_efficiency: 0.7\n  joints:\n"
        "    right_arm_tilt_joint: {gain: 1.25, method: figure_2_1_slope, slope: 0.8}\n"
        "    right_arm_pan_joint:\n      gain: 0.8\n")
    gains = load_joint_gains(path)
    assert gains == {"right_arm_tilt_joint": 1.25, "right_arm_pan_joint": 0.8}
    est = ForceEstimator(model=model, joint_gains=gains)
    base = ForceEstimator(EstimatorConfig(method="baseline"), model=model, joint_gains=gains)
    assert est.torque_per_amp[1, 0] == pytest.approx(1.25 * base.torque_per_amp[1, 0])
    assert est.torque_per_amp[0, 0] == pytest.approx(base.torque_per_amp[0, 0])
    (tmp_path / "bad.yaml").write_text(
        "joint_torque_gains:\n  joints:\n    right_arm_tilt_joint: {gain: -1}\n")
    with pytest.raises(ForceEstimatorError):
        load_joint_gains(tmp_path / "bad.yaml")
    with pytest.raises(ForceEstimatorError):
        load_joint_gains(tmp_path / "missing.yaml")
