"""The on-board motor servo: PD / PI / current modes, limits, mode switching, rejected
references, and stability of the default gains at 2 kHz on the URDF's dynamics."""

import copy

import numpy as np
import pytest
from ubot5_description.actuators import load_actuator_table
from ubot5_description.paths import urdf_path
from ubot5_sim.friction import transmission_torques
from ubot5_sim.hardware_truth import load_truth_config
from ubot5_sim.servo import (
    MotorServo,
    ServoCommandError,
    ServoGainsError,
    ServoMode,
    load_servo_gains,
)

NOMINAL_ETA = 0.7


@pytest.fixture(scope="module")
def table():
    return load_actuator_table()


@pytest.fixture
def servo(table):
    return MotorServo(table)


def joint(table, name):
    return table.index(name)


def all_joints(table):
    return np.arange(len(table.joint_names))


def test_starts_idle_in_current_mode(servo, table):
    n = len(table.joint_names)
    assert np.all(servo.mode == ServoMode.CURRENT)
    np.testing.assert_array_equal(servo.current_command(np.ones(n), np.ones(n)), 0.0)


def test_default_gains_give_a_few_hundred_n_m_per_rad_and_mrad_stiction_errors(servo, table):
    tilt = joint(table, "left_arm_tilt_joint")
    assert servo.position_kp_a_per_rad[tilt] == pytest.approx(120.0)
    stiffness = servo.position_kp_a_per_rad * table.torque_per_amp_nm * NOMINAL_ETA
    assert 200.0 <= stiffness[tilt] <= 500.0
    stiction = load_truth_config()["friction"]["kinds"]
    for kind in ("tilt", "pan", "twist", "elbow"):
        i = joint(table, f"right_arm_{kind}_joint")
        error_rad = np.mean(stiction[kind]["stiction_nm"]) / stiffness[i]
        assert 0.002 <= error_rad <= 0.006, kind  # the thesis's routine moves by 0.003 rad


def test_current_limits_within_the_h_bridge(servo, table):
    assert np.all(servo.current_limit_a <= table.hbridge_continuous_current_a)
    assert servo.current_limit_a[joint(table, "left_arm_tilt_joint")] == pytest.approx(3.0)
    assert servo.current_limit_a[joint(table, "left_arm_pan_joint")] == pytest.approx(2.8)


def test_position_mode_is_a_pd_without_integral(servo, table):
    n = len(table.joint_names)
    q_ref = np.linspace(-0.01, 0.01, n)
    qd_ref = np.full(n, 0.05)
    servo.set_position(all_joints(table), q_ref, qd_ref)
    q, qd = np.zeros(n), np.full(n, 0.02)
    expected = (servo.position_kp_a_per_rad * q_ref
                + servo.position_kd_a_s_per_rad * (qd_ref - qd))
    for _ in range(100):  # the same error gives the same current: nothing integrates
        command = servo.current_command(q, qd)
    np.testing.assert_allclose(command, expected)
    assert np.all(servo.mode == ServoMode.POSITION)


def test_hold_is_position_mode_at_rest(servo, table):
    tilt = joint(table, "left_arm_tilt_joint")
    servo.hold([tilt], [0.3])
    assert servo.mode[tilt] == ServoMode.POSITION
    assert servo.position_ref_rad[tilt] == 0.3 and servo.velocity_ref_rad_s[tilt] == 0.0
    n = len(table.joint_names)
    q = np.zeros(n)
    q[tilt] = 0.3 - 0.003
    command = servo.current_command(q, np.zeros(n))
    assert command[tilt] == pytest.approx(servo.position_kp_a_per_rad[tilt] * 0.003)


def test_outputs_saturate_at_the_current_limits(servo, table):
    n = len(table.joint_names)
    servo.set_position(all_joints(table), np.full(n, 1.0))
    np.testing.assert_allclose(servo.current_command(np.zeros(n), np.zeros(n)),
                               servo.current_limit_a)
    np.testing.assert_allclose(servo.current_command(np.full(n, 2.0), np.zeros(n)),
                               -servo.current_limit_a)
    servo.set_current(all_joints(table), np.full(n, 5.0))
    np.testing.assert_allclose(servo.current_command(np.zeros(n), np.zeros(n)),
                               servo.current_limit_a)


def test_current_mode_passes_the_reference(servo, table):
    n = len(table.joint_names)
    servo.hold(all_joints(table), np.zeros(n))
    elbow = joint(table, "right_arm_elbow_joint")
    servo.set_current(elbow, 0.7)
    command = servo.current_command(np.full(n, 0.1), np.full(n, 1.0))
    assert command[elbow] == pytest.approx(0.7)
    others = np.arange(n) != elbow
    assert np.all(command[others] < 0)  # the others still hold position
    assert servo.mode[elbow] == ServoMode.CURRENT and servo.current_ref_a[elbow] == 0.7


def test_velocity_mode_is_a_pi_with_anti_windup(servo, table):
    n = len(table.joint_names)
    wheels = [joint(table, "left_wheel_joint"), joint(table, "right_wheel_joint")]
    servo.set_velocity(wheels, [1.0, -1.0])
    kv = servo.velocity_kp_a_s_per_rad[wheels]
    ki = servo.velocity_ki_a_per_rad[wheels]
    qd = np.zeros(n)
    qd[wheels] = [0.8, -0.8]
    steps = 50
    for _ in range(steps):
        command = servo.current_command(np.zeros(n), qd)
    integral = 0.2 * steps * servo.period_s
    np.testing.assert_allclose(command[wheels], np.array([1, -1]) * (kv * 0.2 + ki * integral))
    for _ in range(round(20.0 / servo.period_s)):  # wind up for 20 s
        servo.current_command(np.zeros(n), qd)
    qd[wheels] = [1.0, -1.0]
    at_reference = servo.current_command(np.zeros(n), qd)[wheels]
    np.testing.assert_allclose(np.abs(at_reference), servo.current_limit_a[wheels])
    qd[wheels] = [1.5, -1.5]  # overshoot: the output must come down at once
    overshoot = servo.current_command(np.zeros(n), qd)[wheels]
    assert np.all(np.abs(overshoot) < servo.current_limit_a[wheels] - kv * 0.4)


def test_new_velocity_reference_keeps_the_integral(servo, table):
    n = len(table.joint_names)
    wheel = joint(table, "left_wheel_joint")
    servo.set_velocity([wheel], [1.0])
    for _ in range(200):
        servo.current_command(np.zeros(n), np.zeros(n))
    servo.set_velocity([wheel], [0.0])
    command = servo.current_command(np.zeros(n), np.zeros(n))
    assert command[wheel] > 0.5 * servo.velocity_ki_a_per_rad[wheel] * 200 * servo.period_s


def test_entering_velocity_mode_keeps_the_holding_current(servo, table):
    n = len(table.joint_names)
    tilt = joint(table, "left_arm_tilt_joint")
    servo.hold([tilt], [0.01])
    holding = servo.current_command(np.zeros(n), np.zeros(n))[tilt]
    assert holding > 1.0
    servo.set_velocity([tilt], [0.0])
    assert servo.current_command(np.zeros(n), np.zeros(n))[tilt] == pytest.approx(holding,
                                                                                   rel=1e-3)
    servo.set_current([tilt], 0.0)
    servo.current_command(np.zeros(n), np.zeros(n))
    servo.set_velocity([tilt], [0.0])  # from 0 A: starts from 0 A, no stale integral
    assert servo.current_command(np.zeros(n), np.zeros(n))[tilt] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_references_are_rejected_and_change_nothing(servo, table, bad):
    n = len(table.joint_names)
    servo.hold(all_joints(table), np.zeros(n))
    before = (servo.mode.copy(), servo.position_ref_rad.copy())
    pan = joint(table, "left_arm_pan_joint")
    for command in (lambda: servo.set_position([pan, 0], [0.1, bad]),
                    lambda: servo.set_position([pan], [0.1], [bad]),
                    lambda: servo.hold([pan], [bad]),
                    lambda: servo.set_velocity([pan], [bad]),
                    lambda: servo.set_current([pan], [bad])):
        with pytest.raises(ServoCommandError, match="NaN/Inf"):
            command()
    with pytest.raises(ServoCommandError, match="left_wheel_joint"):
        servo.set_position([pan, 0], [0.1, bad])
    assert issubclass(ServoCommandError, ValueError)
    np.testing.assert_array_equal(servo.mode, before[0])
    np.testing.assert_array_equal(servo.position_ref_rad, before[1])


def test_validate_indices(servo, table):
    n = len(table.joint_names)
    np.testing.assert_array_equal(servo.validate_indices([3, 1]), [3, 1])
    np.testing.assert_array_equal(servo.validate_indices(np.int64(2)), [2])
    for bad in ([n], [-1], [1, 1], [0.5], [[0, 1]], [True]):
        with pytest.raises(ServoCommandError):
            servo.validate_indices(bad)
    with pytest.raises(ServoCommandError, match="expected 2"):
        servo.set_position([0, 1], [0.1, 0.2, 0.3])


def test_state_is_read_only_outside_the_setters(servo):
    with pytest.raises(ValueError):
        servo.mode[0] = ServoMode.POSITION
    with pytest.raises(ValueError):
        servo.position_ref_rad[0] = 1.0


def test_bad_gains_are_rejected(table):
    gains = load_servo_gains()
    broken = copy.deepcopy(gains)
    del broken["kinds"]["twist"]["position_kp_a_per_rad"]
    with pytest.raises(ServoGainsError):
        MotorServo(table, broken)
    negative = copy.deepcopy(gains)
    negative["kinds"]["pan"]["position_kd_a_s_per_rad"] = -1.0
    with pytest.raises(ServoGainsError):
        MotorServo(table, negative)


def worst_case_plant(table):
    """Per joint the lowest true efficiency of its transmission kind (the largest back-driven
    gain) and the highest viscous friction of its joint kind."""
    truth = load_truth_config()
    eta_min = np.array([truth["efficiency"][kind][0] for kind in table.transmission])
    kinds = truth["friction"]["kinds"]
    viscous = np.array([next(kinds[k]["viscous_nm_s_per_rad"][1] for k in kinds
                             if k in name.split("_")) for name in table.joint_names])
    return eta_min, viscous


def test_default_gains_stable_at_2_khz_on_the_urdf_with_margin(servo, table):
    """Linearised closed loop of all 11 joints, semi-implicit Euler at the servo period.

    Back-driven gain torque_per_amp / eta_min, gains and viscous friction x1.5, over random
    postures: the spectral radius of the step map must stay below 1.
    """
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(urdf_path()))
    data = model.createData()
    dofs = np.array([model.idx_vs[model.getJointId(name)] for name in table.joint_names])
    revolute = [model.getJointId(name) for name in table.joint_names
                if model.nqs[model.getJointId(name)] == 1]
    eta_min, viscous = worst_case_plant(table)
    margin = 1.5
    gain = table.torque_per_amp_nm / eta_min
    stiffness = margin * gain * np.maximum(servo.position_kp_a_per_rad,
                                           servo.velocity_ki_a_per_rad)
    damping = margin * (gain * np.maximum(servo.position_kd_a_s_per_rad,
                                          servo.velocity_kp_a_s_per_rad) + viscous)
    dt, n = servo.period_s, len(dofs)
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(300):
        q = pin.neutral(model)
        for j in revolute:
            i = model.idx_qs[j]
            q[i] = rng.uniform(model.lowerPositionLimit[i], model.upperPositionLimit[i])
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        inverse = np.linalg.inv(mass[np.ix_(dofs, dofs)])
        a_q = -dt * inverse * stiffness
        a_v = np.eye(n) - dt * inverse * damping
        step_map = np.block([[np.eye(n) + dt * a_q, dt * a_v], [a_q, a_v]])
        worst = max(worst, np.max(np.abs(np.linalg.eigvals(step_map))))
    assert worst < 1.0


def test_tilt_settles_within_the_stiction_band_at_its_lightest(servo, table):
    """Nonlinear 1-DOF check: servo + transmission + friction at tilt's lowest effective
    inertia (0.34 g m^2, arm along the tilt axis), a 0.05 rad step."""
    n = len(table.joint_names)
    tilt = joint(table, "left_arm_tilt_joint")
    k = table.torque_per_amp_nm[tilt]
    eta, stiction, coulomb, viscous, inertia = 0.64, 0.95, 0.66, 0.045, 3.4e-4
    q, v = np.zeros(n), np.zeros(n)
    servo.hold([tilt], [0.05])
    for _ in range(round(2.0 / servo.period_s)):
        current = servo.current_command(q, v)[tilt]
        applied, limit = transmission_torques(k * current, v[tilt], eta, stiction, coulomb,
                                              viscous)
        stop = -(inertia * v[tilt] / servo.period_s + applied)
        v[tilt] += (applied + np.clip(stop, -limit, limit)) * servo.period_s / inertia
        q[tilt] += v[tilt] * servo.period_s
        assert abs(q[tilt]) < 0.2  # no runaway
    stiffness = servo.position_kp_a_per_rad[tilt] * k * eta
    assert abs(v[tilt]) < 1e-9
    assert abs(0.05 - q[tilt]) <= stiction / stiffness
