"""ArmModel against Pinocchio directly and against finite differences."""

import numpy as np
import pinocchio as pin
import pytest
from ubot5_force.arm_model import ARMS, ArmModel, ArmModelError, arm_joint_names


@pytest.fixture(scope="module")
def model():
    return ArmModel()


def _random_posture(rng):
    names = ["left_wheel_joint", "right_wheel_joint", "trunk_joint"]
    names += list(arm_joint_names("left") + arm_joint_names("right"))
    q = rng.uniform(-0.8, 0.8, size=len(names))
    return names, q


def test_shapes_and_names(model):
    assert model.model.nq == 13 and model.model.nv == 11
    for arm in ARMS:
        assert model.arm_joint_names(arm) == tuple(
            f"{arm}_arm_{j}_joint" for j in ("tilt", "pan", "twist", "elbow"))
        assert model.jacobian_base(arm).shape == (3, 4)
        assert model.end_effector_position_base(arm).shape == (3,)
        assert model.gravity_torques_nm(arm).shape == (4,)


def test_wheels_stored_as_cos_sin(model):
    model.update(["left_wheel_joint"], [0.7])
    jid = model.model.getJointId("left_wheel_joint")
    iq = model.model.joints[jid].idx_q
    np.testing.assert_allclose(model.q[iq:iq + 2], [np.cos(0.7), np.sin(0.7)])


def test_against_pinocchio_directly(model):
    rng = np.random.default_rng(1)
    m = model.model
    d = m.createData()
    for _ in range(5):
        names, values = _random_posture(rng)
        model.update(names, values)
        q = model.q.copy()
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        g = pin.computeGeneralizedGravity(m, d, q)
        for arm in ARMS:
            fid = m.getFrameId(f"{arm}_end_effector")
            cols = [m.joints[m.getJointId(n)].idx_v for n in arm_joint_names(arm)]
            jac = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)[:3, cols]
            np.testing.assert_allclose(model.jacobian_base(arm), jac, atol=1e-12)
            np.testing.assert_allclose(model.end_effector_position_base(arm),
                                       d.oMf[fid].translation, atol=1e-12)
            np.testing.assert_allclose(model.gravity_torques_nm(arm), g[cols], atol=1e-12)


def test_jacobian_finite_differences(model):
    rng = np.random.default_rng(2)
    names, values = _random_posture(rng)
    h = 1e-6
    for arm in ARMS:
        model.update(names, values)
        jac = model.jacobian_base(arm)
        arm_names = arm_joint_names(arm)
        q0 = model.arm_positions_rad(arm)
        for j in range(4):
            dq = np.zeros(4)
            dq[j] = h
            model.update(arm_names, q0 + dq)
            plus = model.end_effector_position_base(arm)
            model.update(arm_names, q0 - dq)
            minus = model.end_effector_position_base(arm)
            np.testing.assert_allclose((plus - minus) / (2 * h), jac[:, j], atol=1e-7)
        model.update(arm_names, q0)


def test_gravity_is_gradient_of_potential(model):
    """g(q) = dV/dq with V the potential energy (finite differences)."""
    rng = np.random.default_rng(3)
    names, values = _random_posture(rng)
    m = model.model
    d = m.createData()
    h = 1e-6
    for arm in ARMS:
        model.update(names, values)
        g = model.gravity_torques_nm(arm)
        q0 = model.arm_positions_rad(arm)
        for j in range(4):
            energies = []
            for s in (1, -1):
                dq = np.zeros(4)
                dq[j] = s * h
                model.update(arm_joint_names(arm), q0 + dq)
                energies.append(pin.computePotentialEnergy(m, d, model.q))
            assert abs((energies[0] - energies[1]) / (2 * h) - g[j]) < 1e-6
        model.update(arm_joint_names(arm), q0)


def test_gravity_at_rest_is_holding_torque(model):
    """The static torque that holds the arm: rnea(q, 0, 0) = g(q)."""
    model.update(*_random_posture(np.random.default_rng(4)))
    tau = pin.rnea(model.model, model.model.createData(), model.q, np.zeros(11), np.zeros(11))
    for arm in ARMS:
        np.testing.assert_allclose(model.gravity_torques_nm(arm),
                                   tau[model.arm_v_indices(arm)], atol=1e-12)


def test_dynamics_mass_matrix_symmetric(model):
    model.update(*_random_posture(np.random.default_rng(5)))
    model.update(["right_arm_tilt_joint"], [0.1], [0.5])
    mass, cor, grav = model.dynamics()
    np.testing.assert_allclose(mass, mass.T, atol=1e-14)
    # M_dot - 2C is skew-symmetric is checked implicitly by the observer test; here C v = nle - g
    nle = pin.nonLinearEffects(model.model, model.model.createData(), model.q, model.v)
    np.testing.assert_allclose(cor @ model.v + grav, nle, atol=1e-10)


def test_bad_input(model):
    with pytest.raises(ArmModelError):
        model.update(["no_such_joint"], [0.0])
    with pytest.raises(ArmModelError):
        model.update(["right_arm_tilt_joint", "right_arm_pan_joint"], [0.0])
    with pytest.raises(ArmModelError):
        model.update(["right_arm_tilt_joint"], [float("nan")])
    with pytest.raises(ArmModelError):
        model.update(["right_arm_tilt_joint", "right_arm_tilt_joint"], [0.0, 0.1])
    with pytest.raises(ArmModelError):
        model.jacobian_base("middle")
