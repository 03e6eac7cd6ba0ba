"""Motor model: eqs. 2.1 / 2.2 with the nominal actuator table, gains, inverse, errors."""

import numpy as np
import pytest
from ubot5_description.actuators import load_actuator_table
from ubot5_driver.motor_model import MotorModel, MotorModelError

ARM = [f"right_arm_{j}_joint" for j in ("tilt", "pan", "twist", "elbow")]


@pytest.fixture(scope="module")
def table():
    return load_actuator_table()


def test_equations_2_1_and_2_2_with_nominal_values(table):
    model = MotorModel(table, joint_names=ARM)
    k = table.subset(ARM).torque_per_amp_nm  # Kt Rg Rp
    current = np.array([1.0, -0.5, 0.25, 2.0])
    np.testing.assert_allclose(model.joint_torques_nm(current), k * current / 0.70)
    np.testing.assert_allclose(model.joint_torques_nm(current, mode="driving"),
                               k * current * 0.70)
    # tilt: Kt 0.0259 * Rg 43 * Rp 3 = 3.3411 N m/A -> 4.773 N m at 1 A back-driven
    assert model.joint_torques_nm(current)[0] == pytest.approx(0.0259 * 43 * 3 / 0.7)


@pytest.mark.parametrize("mode", ["backdriven", "driving", "auto"])
def test_round_trip_current_torque_current(table, mode):
    model = MotorModel(table, {"right_arm_pan_joint": 0.8, "right_arm_elbow_joint": 1.3},
                       joint_names=ARM)
    rng = np.random.default_rng(0)
    currents = rng.uniform(-2.5, 2.5, size=(50, 4))
    velocities = rng.uniform(-1.0, 1.0, size=(50, 4))
    for i, v in zip(currents, velocities):
        tau = model.joint_torques_nm(i, v, mode=mode)
        np.testing.assert_allclose(model.currents_for_torques_a(tau, v, mode=mode), i,
                                   rtol=1e-12, atol=1e-12)


def test_gains_scale_the_torques(table):
    plain = MotorModel(table, joint_names=ARM)
    gained = MotorModel(table, {"right_arm_pan_joint": 1.25}, joint_names=ARM)
    current = np.ones(4)
    ratio = gained.joint_torques_nm(current) / plain.joint_torques_nm(current)
    np.testing.assert_allclose(ratio, [1.0, 1.25, 1.0, 1.0])
    by_array = MotorModel(table, [1.0, 1.25, 1.0, 1.0], joint_names=ARM)
    np.testing.assert_allclose(by_array.joint_torques_nm(current), gained.joint_torques_nm(current))


def test_auto_mode_picks_the_power_flow(table):
    model = MotorModel(table, joint_names=ARM)
    current = np.array([1.0, 1.0, -1.0, 1.0])
    velocity = np.array([0.5, -0.5, -0.5, 0.0])  # drive, back-driven, drive, at rest
    tau = model.joint_torques_nm(current, velocity, mode="auto")
    drive = model.joint_torques_nm(current, mode="driving")
    back = model.joint_torques_nm(current, mode="backdriven")
    np.testing.assert_allclose(tau, [drive[0], back[1], drive[2], back[3]])
    np.testing.assert_allclose(model.joint_torques_nm(current, None, "auto"), back)


def test_breakaway_load_recovers_the_load_with_known_efficiency(table):
    eta, scale = 0.62, 1.1
    model = MotorModel(table, {n: {"gain": 1.0, "efficiency": eta, "current_scale": scale}
                               for n in ARM}, joint_names=ARM)
    k = model.torque_per_amp_nm * scale
    load = np.array([1.5, -0.8, 0.1, 0.0])
    friction = np.array([0.9, 0.6, 0.3, 0.5])
    # breakaway torques of the efficiency band (see ubot5_driver.stiction_routine)
    tau_plus = np.where(load + friction > 0, (load + friction) / eta, eta * (load + friction))
    tau_minus = np.where(load - friction > 0, eta * (load - friction), (load - friction) / eta)
    out = model.breakaway_load(tau_plus / k, tau_minus / k)
    np.testing.assert_allclose(out.load_nm, load, atol=1e-12)
    np.testing.assert_allclose(out.friction_nm, friction, atol=1e-12)


@pytest.mark.parametrize("bad", [[1.0, 2.0, 3.0], [1.0, np.nan, 0.0, 0.0],
                                 [1.0, np.inf, 0.0, 0.0], "x"])
def test_domain_errors(table, bad):
    model = MotorModel(table, joint_names=ARM)
    with pytest.raises(MotorModelError):
        model.joint_torques_nm(bad)
    with pytest.raises(MotorModelError):
        model.currents_for_torques_a(bad)


def test_invalid_construction(table):
    with pytest.raises(MotorModelError):
        MotorModel(table, joint_names=["no_such_joint"])
    with pytest.raises(MotorModelError):
        MotorModel(table, {"right_arm_tilt_joint": -1.0}, joint_names=ARM)
    with pytest.raises(MotorModelError):
        MotorModel(table, [1.0, 1.0], joint_names=ARM)
    with pytest.raises(MotorModelError):
        MotorModel(table, joint_names=ARM).joint_torques_nm(np.ones(4), mode="sideways")
