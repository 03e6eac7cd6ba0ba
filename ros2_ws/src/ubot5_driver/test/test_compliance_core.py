"""The compliance controller core: springs, profile, moving equilibrium, gravity, currents,
endpoint control, modes and the watchdog (no simulator, no ROS)."""

import math

import numpy as np
import pinocchio as pin
import pytest
from ubot5_description.actuators import load_actuator_table
from ubot5_driver.arm_compliance import (
    ArmComplianceController,
    ComplianceConfig,
    ComplianceError,
)
from ubot5_driver.endpoint_controller import (
    EndpointTargetError,
    damped_pseudo_inverse,
    endpoint_step_rad,
)
from ubot5_driver.force_profile import ForceProfile, ForceProfileError
from ubot5_driver.moving_point import MovingPoint, MovingPointError
from ubot5_driver.virtual_spring import SpringError, SpringGains, spring_force_n

BUMPER = np.array([-0.12217304763960307, 0.0, 0.1, 0.10471975511965978])
DT = 0.002


# Springs -------------------------------------------------------------------------------------
def test_radial_spring_is_linear_and_isotropic_in_the_horizontal_plane():
    gains = SpringGains(radial_stiffness_n_per_m=200.0, max_force_n=100.0)
    for angle in np.linspace(0, 2 * math.pi, 7):
        d = 0.03 * np.array([math.cos(angle), math.sin(angle), 0.0])
        np.testing.assert_allclose(spring_force_n(gains, d), -200.0 * d, atol=1e-12)
        np.testing.assert_allclose(spring_force_n(gains, 2 * d), -400.0 * d, atol=1e-12)


def test_vertical_spring_is_soft_above_and_stiff_below_the_equilibrium():
    gains = SpringGains(vertical_stiffness_up_n_per_m=100.0,
                        vertical_stiffness_down_n_per_m=900.0, max_force_n=100.0)
    up = spring_force_n(gains, [0.0, 0.0, 0.02])
    down = spring_force_n(gains, [0.0, 0.0, -0.02])
    assert up[2] == pytest.approx(-2.0)
    assert down[2] == pytest.approx(18.0)
    assert spring_force_n(gains, [0.0, 0.0, 0.0]) == pytest.approx(np.zeros(3))


def test_damping_opposes_velocity_and_force_is_capped():
    gains = SpringGains(horizontal_damping_n_s_per_m=10.0, vertical_damping_n_s_per_m=20.0,
                        max_force_n=5.0)
    f = spring_force_n(gains, np.zeros(3), [0.1, 0.0, -0.1])
    np.testing.assert_allclose(f[:2], [-1.0, 0.0])
    assert f[2] == pytest.approx(2.0)
    big = spring_force_n(gains, [1.0, 0.0, 0.0])
    assert np.linalg.norm(big) == pytest.approx(5.0)


def test_spring_rejects_bad_input():
    with pytest.raises(SpringError):
        SpringGains(radial_stiffness_n_per_m=-1.0)
    with pytest.raises(SpringError):
        spring_force_n(SpringGains(), [math.nan, 0.0, 0.0])
    with pytest.raises(SpringError):
        spring_force_n(SpringGains(), [0.0, 0.0])


# Moving equilibrium, force profile -------------------------------------------------------------
def test_moving_point_advances_at_its_speed_along_a_path():
    p = MovingPoint([0.0, 0.0, 0.0], 0.1)
    p.set_path([[0.1, 0.0, 0.0], [0.1, 0.1, 0.0]])
    p.advance(0.5)
    np.testing.assert_allclose(p.position_m, [0.05, 0.0, 0.0])
    p.advance(1.0)
    np.testing.assert_allclose(p.position_m, [0.1, 0.05, 0.0])
    assert not p.reached
    p.advance(10.0)
    np.testing.assert_allclose(p.position_m, [0.1, 0.1, 0.0])
    assert p.reached
    with pytest.raises(MovingPointError):
        p.set_target([math.inf, 0.0, 0.0])


def test_force_profile_ramps_holds_and_ramps_down():
    profile = ForceProfile([0.0, 2.0, 0.0], 7.0, ramp_s=1.0, hold_s=2.0, start_s=10.0)
    assert profile.magnitude_at(10.0) == 0.0
    assert profile.magnitude_at(10.5) == pytest.approx(3.5)
    np.testing.assert_allclose(profile.force_n(11.5), [0.0, 7.0, 0.0])
    assert profile.phase(12.9) == "hold"
    assert profile.magnitude_at(13.25) == pytest.approx(5.25)
    assert profile.done(14.0) and profile.magnitude_at(14.0) == 0.0
    with pytest.raises(ForceProfileError):
        ForceProfile([0.0, 0.0, 0.0], 1.0, 1.0, 1.0, 0.0)


# The arm controller -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def table():
    return load_actuator_table()


def _controller(table, **config):
    return ArmComplianceController("right", ComplianceConfig(**config), gains=None, table=table)


def test_model_gravity_torques_match_pinocchio(table):
    ctl = _controller(table, friction_compensation_fraction=0.0,
                      coulomb_compensation_fraction=0.0)
    q = np.array([0.4, 0.2, -0.3, 0.5])
    ctl.update(0.0, q, np.zeros(4))
    ctl.set_mode("compliant")
    cmd = ctl.update(DT, q, np.zeros(4))
    # At the equilibrium and at rest the spring adds nothing: tau = tau_gravity.
    np.testing.assert_allclose(cmd.torques_nm, _pinocchio_gravity_nm(ctl.joint_names, q),
                               atol=1e-9)
    assert np.allclose(cmd.spring_force_n, 0.0)


def test_gravity_torques_follow_a_pitched_base(table):
    """On a base pitched forward by 10 deg (gravity from the IMU tilt, in base axes) the
    gravity torques are Pinocchio's with that gravity vector, not the level ones."""
    pitch = math.radians(10.0)
    gravity_base = np.array([9.81 * math.sin(pitch), 0.0, -9.81 * math.cos(pitch)])
    ctl = _controller(table, friction_compensation_fraction=0.0,
                      coulomb_compensation_fraction=0.0)
    q = np.array([0.4, 0.2, -0.3, 0.5])
    ctl.update(0.0, q, np.zeros(4))
    ctl.set_mode("compliant")
    level = ctl.update(DT, q, np.zeros(4)).torques_nm
    ctl.set_gravity_base(gravity_base)
    pitched = ctl.update(2 * DT, q, np.zeros(4)).torques_nm
    np.testing.assert_allclose(pitched, _pinocchio_gravity_nm(ctl.joint_names, q, gravity_base),
                               atol=1e-9)
    assert np.abs(pitched - level).max() > 0.05  # [N m]: the tilt matters at 10 deg
    with pytest.raises(ComplianceError):
        ctl.set_gravity_base([0.0, float("nan"), -9.81])


def _urdf():
    from ubot5_description.paths import urdf_path

    return urdf_path()


def _pinocchio_gravity_nm(joint_names, q, gravity_m_s2=None):
    """Pinocchio's own gravity torques [N m] of the named joints at q (other joints neutral),
    for gravity [m/s^2] in base axes (default its -9.81 z)."""
    model = pin.buildModelFromUrdf(str(_urdf()))
    if gravity_m_s2 is not None:
        model.gravity.linear = np.asarray(gravity_m_s2, dtype=float)
    data = model.createData()
    qp = pin.neutral(model)
    v_idx = []
    for name, value in zip(joint_names, q):
        joint = model.joints[model.getJointId(name)]
        qp[joint.idx_q] = value
        v_idx.append(joint.idx_v)
    return pin.computeGeneralizedGravity(model, data, qp)[v_idx]


def _frictionless_compliant(table):
    """A controller without friction compensation, compliant in the bumper posture."""
    ctl = _controller(table, friction_compensation_fraction=0.0,
                      coulomb_compensation_fraction=0.0)
    ctl.update(0.0, BUMPER, np.zeros(4))
    ctl.set_mode("compliant")
    ctl.update(DT, BUMPER, np.zeros(4))
    return ctl


def test_spring_torques_are_jacobian_transpose_of_the_spring_force(table):
    ctl = _frictionless_compliant(table)
    gravity = ctl.model.gravity_torques_nm("right")
    x0 = ctl.model.end_effector_position_base("right")
    ctl.set_equilibrium_target(x0 + [0.0, 0.02, -0.01], speed_m_s=100.0)
    cmd = ctl.update(2 * DT, BUMPER, np.zeros(4))
    jac = ctl.model.jacobian_base("right")
    np.testing.assert_allclose(cmd.deflection_m, [0.0, -0.02, 0.01], atol=1e-12)
    np.testing.assert_allclose(cmd.spring_force_n, [0.0, 5.0, -2.5])  # 250 N/m up and side
    np.testing.assert_allclose(cmd.torques_nm, gravity + jac.T @ cmd.spring_force_n, atol=1e-9)


def test_currents_follow_eq_2_1_and_2_2_by_the_direction_of_motion(table):
    ctl = _controller(table, blend_s=0.0, friction_compensation_fraction=0.0,
                      coulomb_compensation_fraction=0.0)
    ctl.update(0.0, BUMPER, np.zeros(4))
    ctl.set_mode("compliant")
    qd = np.array([0.2, -0.2, 0.2, -0.2])
    cmd = ctl.update(DT, BUMPER, qd)
    k = ctl.motor.torque_per_amp_nm
    eta = ctl.motor.efficiency
    tau = cmd.torques_nm
    driving = tau * qd > 0
    expected = np.where(driving, tau / (k * eta), tau * eta / k)
    np.testing.assert_allclose(cmd.requested_currents_a, expected, rtol=1e-9)


def test_currents_never_exceed_rating_or_thermal_allowance(table):
    ctl = _controller(table, blend_s=0.0)
    ctl.update(0.0, BUMPER, np.zeros(4), np.zeros(4))
    ctl.set_mode("compliant")
    ctl.update(DT, BUMPER, np.zeros(4), np.zeros(4))
    x0 = ctl.model.end_effector_position_base("right")
    ctl.set_equilibrium_target(x0 + [0.0, 0.2, 0.0], speed_m_s=100.0)
    cmd = ctl.update(2 * DT, BUMPER, np.zeros(4), np.zeros(4))
    assert cmd.current_limited.any()
    assert np.all(np.abs(cmd.currents_a) <= ctl.continuous_current_a + 1e-12)
    ctl.thermal.reset(np.full(4, 200.0))  # windings far too hot: no allowance
    cmd = ctl.update(3 * DT, BUMPER, np.zeros(4), np.zeros(4))
    np.testing.assert_allclose(cmd.currents_a, 0.0, atol=1e-12)


def test_sensed_gravity_is_held_from_the_switch(table):
    ctl = _controller(table, gravity_source="sensed", friction_compensation_fraction=0.0,
                      coulomb_compensation_fraction=0.0)
    currents = np.array([0.3, -0.1, 0.05, 0.2])
    for k in range(200):
        ctl.update(k * DT, BUMPER, np.zeros(4), currents)
    sensed = ctl.motor.joint_torques_nm(currents, mode="backdriven")
    ctl.set_mode("compliant")
    q_moved = BUMPER + [0.3, 0.0, 0.0, 0.0]
    cmd = ctl.update(200 * DT, BUMPER, np.zeros(4), currents)
    cmd = ctl.update(201 * DT, q_moved, np.zeros(4), currents)
    jac_f = ctl.model.jacobian_base("right").T @ cmd.spring_force_n
    np.testing.assert_allclose(cmd.torques_nm, sensed + jac_f, atol=1e-6)


def test_hold_to_compliant_switch_has_no_current_jump(table):
    ctl = _controller(table, blend_s=0.1)
    drawn = np.array([0.6, 0.1, -0.2, 0.4])
    for k in range(10):
        hold = ctl.update(k * DT, BUMPER, np.zeros(4), drawn)
        assert hold.mode == "hold"
    ctl.set_mode("compliant")
    previous = drawn / ctl.motor.current_scale
    steps = []
    for k in range(10, 80):
        cmd = ctl.update(k * DT, BUMPER, np.zeros(4), drawn)
        steps.append(np.max(np.abs(cmd.currents_a - previous)))
        previous = cmd.currents_a
    # blended over 0.1 s = 50 cycles: each step at most 1/50 of the total change (+ margin)
    total = np.max(np.abs(previous - drawn / ctl.motor.current_scale))
    assert max(steps) <= total / 50 * 1.5 + 1e-9


def test_compliant_to_hold_offsets_the_reference_by_the_current(table):
    ctl = _controller(table, blend_s=0.0)
    ctl.update(0.0, BUMPER, np.zeros(4))
    ctl.set_mode("compliant")
    cmd = ctl.update(DT, BUMPER, np.zeros(4))
    ctl.set_mode("hold")
    hold = ctl.update(2 * DT, BUMPER, np.zeros(4))
    kp = ctl.hold_stiffness_a_per_rad
    # the servo's PD current kp (q_ref - q) equals the current the arm drew before
    np.testing.assert_allclose(kp * (hold.positions_rad - BUMPER), cmd.currents_a, atol=1e-9)


def test_watchdog_holds_on_stale_inputs_and_resumes(table):
    ctl = _controller(table)
    ctl.update(0.0, BUMPER, np.zeros(4), np.zeros(4))
    ctl.set_mode("compliant")
    first = ctl.update(DT, BUMPER, np.zeros(4), np.zeros(4))
    assert first.mode == "compliant"
    equilibrium = first.equilibrium_m
    stale = ctl.update(0.1, BUMPER, np.zeros(4), np.zeros(4), positions_stamp_s=0.04,
                       currents_stamp_s=0.1)
    assert stale.mode == "hold" and not stale.inputs_fresh
    assert stale.positions_rad is not None
    assert any("stale" in m for m in stale.messages)
    old_currents = ctl.update(0.2, BUMPER, np.zeros(4), np.zeros(4), currents_stamp_s=0.1)
    assert old_currents.mode == "hold"
    pushed = BUMPER + [0.0, -0.1, 0.0, 0.0]  # the arm was pushed while the inputs were stale
    back = ctl.update(0.21, pushed, np.zeros(4), np.zeros(4))
    assert back.mode == "compliant" and back.inputs_fresh
    # it resumes with the equilibrium it had, so the spring pulls the arm back
    np.testing.assert_allclose(back.equilibrium_m, equilibrium, atol=1e-12)
    assert np.linalg.norm(back.deflection_m) > 0.01


def test_bad_input_and_targets_are_rejected(table):
    ctl = _controller(table)
    ctl.update(0.0, BUMPER, np.zeros(4))
    with pytest.raises(ComplianceError):
        ctl.update(DT, [0.0, math.nan, 0.0, 0.0], np.zeros(4))
    with pytest.raises(ComplianceError):
        ctl.update(DT, BUMPER[:3], np.zeros(3))
    with pytest.raises(ComplianceError):
        ctl.set_mode("floppy")
    with pytest.raises(EndpointTargetError):
        ctl.set_equilibrium_target([math.nan, 0.0, 0.3])
    with pytest.raises(EndpointTargetError):
        ctl.set_endpoint_target([1.5, -0.2, 0.3])  # far beyond the 0.4 m reach
    with pytest.raises(EndpointTargetError):
        ctl.set_endpoint_target([0.2, -0.2, -0.2])  # below the floor
    with pytest.raises(ComplianceError):
        ctl.start_force_profile([1.0, 0.0, 0.0], 7.0, 0.5, 1.0, DT)  # not compliant


# Endpoint position control ----------------------------------------------------------------------
def test_pseudo_inverse_step_moves_the_endpoint_by_dx():
    rng = np.random.default_rng(3)
    jac = rng.normal(size=(3, 4))
    dq, dx = endpoint_step_rad(jac, np.zeros(3), [0.1, 0.0, 0.0], 0.1, 0.01, np.zeros(4),
                               posture_rad=np.ones(4), null_space_gain_per_s=5.0,
                               damping_m=0.0)
    np.testing.assert_allclose(dx, [0.001, 0.0, 0.0])
    np.testing.assert_allclose(jac @ dq, dx, atol=1e-12)  # the posture term is in the null space
    np.testing.assert_allclose(jac @ damped_pseudo_inverse(jac, 0.0), np.eye(3), atol=1e-12)


@pytest.mark.parametrize("offset", [(0.05, 0.0, 0.0), (0.0, -0.06, 0.04), (-0.04, 0.03, -0.05)])
def test_endpoint_controller_converges_on_reachable_targets(table, offset):
    """A kinematic arm that is where its position references are (a servo so stiff that the
    gravity offset I / kp of the references vanishes)."""
    dt = 0.01
    ctl = _controller(table, endpoint_speed_m_s=0.1, null_space_gain_per_s=2.0,
                      hold_stiffness_a_per_rad=(1e9, 1e9, 1e9, 1e9))
    q = BUMPER.copy()
    ctl.update(0.0, q, np.zeros(4))
    x0 = ctl.model.end_effector_position_base("right")
    target = x0 + np.asarray(offset)
    ctl.set_endpoint_target(target)
    ctl.set_mode("endpoint")
    distance = np.linalg.norm(offset)
    reached_at = None
    for k in range(1, int((distance / 0.1 + 1.0) / dt)):
        cmd = ctl.update(k * dt, q, np.zeros(4))
        assert cmd.mode == "endpoint"
        q = cmd.positions_rad
        if cmd.target_reached and reached_at is None:
            reached_at = k * dt
    ctl.model.update(ctl.joint_names, q)
    error = np.linalg.norm(ctl.model.end_effector_position_base("right") - target)
    assert error < 1e-3
    assert reached_at is not None and reached_at < distance / 0.1 + 0.5  # about the set speed


def _rest_compensation_nm(table, **config):
    """At rest at the equilibrium (no spring force): tau - tau_gravity [N m]."""
    stiction = {name: {"gain": 1.0, "stiction_nm": 0.3} for name in (
        "right_arm_tilt_joint", "right_arm_pan_joint", "right_arm_twist_joint",
        "right_arm_elbow_joint")}
    ctl = ArmComplianceController("right", ComplianceConfig(**config), gains=stiction,
                                  table=table)
    ctl.update(0.0, BUMPER, np.zeros(4))
    ctl.set_mode("compliant")
    cmd = ctl.update(DT, BUMPER, np.zeros(4))
    assert np.allclose(cmd.spring_force_n, 0.0)
    return ctl, cmd.torques_nm - ctl.model.gravity_torques_nm("right")


def test_yield_bias_leans_the_rest_friction_compensation_toward_giving_way(table):
    _, unbiased = _rest_compensation_nm(table)
    np.testing.assert_allclose(unbiased, 0.0, atol=1e-9)  # no spring torque: no lean
    ctl, biased = _rest_compensation_nm(table, yield_bias_n=2.0)
    lean = ctl.model.jacobian_base("right").T @ np.array([-1.0, 0.0, 0.0])
    leaning = np.abs(lean) * 2.0 > 0.05  # joints the bias turns past direction_torque_nm
    assert leaning.any()
    # those joints get 0.9 x their static friction, in the direction that moves the
    # end-effector backward; the bias force itself is not applied
    np.testing.assert_allclose(biased[leaning], 0.9 * 0.3 * np.sign(lean[leaning]), atol=0.02)
    with pytest.raises(ComplianceError, match="unit vector"):
        ComplianceConfig(yield_bias_n=2.0, yield_direction_base=(1.0, 1.0, 0.0))


def test_null_space_spring_pulls_the_posture_back_without_an_end_effector_force(table):
    ctl = _controller(table, friction_compensation_fraction=0.0,
                      coulomb_compensation_fraction=0.0, null_space_stiffness_nm_per_rad=1.0)
    ctl.update(0.0, BUMPER, np.zeros(4))
    ctl.set_mode("compliant")
    ctl.update(DT, BUMPER, np.zeros(4))
    # the elbow's swing about the shoulder-wrist line: a null-space step from the posture
    jac = ctl.model.jacobian_base("right")
    null = np.eye(4) - np.linalg.pinv(jac) @ jac
    step = null @ np.array([0.0, 0.0, 0.3, 0.0])
    assert np.linalg.norm(step) > 0.05
    swung = np.asarray(BUMPER) + step
    ctl.set_equilibrium_target(ctl.model.end_effector_position_base("right"), speed_m_s=100.0)
    cmd = ctl.update(2 * DT, swung, np.zeros(4))
    jac = ctl.model.jacobian_base("right")
    extra = cmd.torques_nm - ctl.model.gravity_torques_nm("right") - jac.T @ cmd.spring_force_n
    assert np.linalg.norm(extra) > 0.01  # a torque back toward the posture ...
    assert float(extra @ step) < 0.0
    np.testing.assert_allclose(np.linalg.pinv(jac).T @ extra, 0.0, atol=1e-9)  # ... no force
    with pytest.raises(ComplianceError):
        ComplianceConfig(null_space_stiffness_nm_per_rad=-1.0)


def _null_space_extra_nm(ctl, q, dt_s):
    cmd = ctl.update(dt_s, q, np.zeros(4))
    jac = ctl.model.jacobian_base("right")
    return jac, cmd.torques_nm - ctl.model.gravity_torques_nm("right") - jac.T @ cmd.spring_force_n


def test_hold_null_posture_holds_the_posture_it_has_now_until_released(table):
    ctl = _controller(table, friction_compensation_fraction=0.0,
                      coulomb_compensation_fraction=0.0)  # no null-space spring configured
    ctl.update(0.0, BUMPER, np.zeros(4))
    ctl.set_mode("compliant")
    jac = ctl.model.jacobian_base("right")
    swing = (np.eye(4) - np.linalg.pinv(jac) @ jac) @ np.array([0.0, 0.0, 0.3, 0.0])
    held = np.asarray(BUMPER) + swing  # the posture when the hold starts (e.g. the squeeze)
    ctl.update(DT, held, np.zeros(4))
    ctl.set_equilibrium_target(ctl.model.end_effector_position_base("right"), speed_m_s=100.0)
    _, free = _null_space_extra_nm(ctl, BUMPER, 2 * DT)
    np.testing.assert_allclose(free, 0.0, atol=1e-9)  # left to friction: no torque
    ctl.update(3 * DT, held, np.zeros(4))
    ctl.hold_null_posture(1.0)
    jac, extra = _null_space_extra_nm(ctl, BUMPER, 4 * DT)  # swung back toward the bumper
    assert float(extra @ swing) > 0.01  # pulled toward the held posture, not the bumper's
    np.testing.assert_allclose(np.linalg.pinv(jac).T @ extra, 0.0, atol=1e-9)  # no force
    ctl.hold_null_posture(None)
    _, released = _null_space_extra_nm(ctl, BUMPER, 5 * DT)
    np.testing.assert_allclose(released, 0.0, atol=1e-9)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ComplianceError, match="null-space stiffness"):
            ctl.hold_null_posture(bad)


def test_hold_null_posture_needs_joint_positions(table):
    ctl = _controller(table)
    with pytest.raises(ComplianceError, match="no joint positions"):
        ctl.hold_null_posture(1.0)


def test_a_new_compliant_entry_ends_the_null_posture_hold(table):
    ctl = _frictionless_compliant(table)
    ctl.hold_null_posture(1.0)
    ctl.set_mode("hold")
    ctl.update(2 * DT, BUMPER, np.zeros(4))
    ctl.set_mode("compliant")
    ctl.update(3 * DT, BUMPER, np.zeros(4))
    jac = ctl.model.jacobian_base("right")
    swung = np.asarray(BUMPER) + (np.eye(4) - np.linalg.pinv(jac) @ jac) @ np.array(
        [0.0, 0.0, 0.3, 0.0])
    ctl.set_equilibrium_target(ctl.model.end_effector_position_base("right"), speed_m_s=100.0)
    _, extra = _null_space_extra_nm(ctl, swung, 4 * DT)
    np.testing.assert_allclose(extra, 0.0, atol=1e-9)
