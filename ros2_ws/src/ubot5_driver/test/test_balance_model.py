"""The wheeled-inverted-pendulum model against Pinocchio's full floating-base dynamics."""

import math

import numpy as np
import pinocchio as pin
import pytest
from ubot5_description.paths import urdf_path
from ubot5_driver.balance_model import WHEEL_JOINTS, BalanceModel, BalanceModelError

ARM_FORWARD = {"left_arm_tilt_joint": 1.2, "right_arm_tilt_joint": 1.2,
               "left_arm_elbow_joint": -1.0, "right_arm_elbow_joint": -1.0}


@pytest.fixture(scope="module")
def model():
    return BalanceModel()


def test_masses_and_geometry_from_the_urdf(model):
    full = pin.buildModelFromUrdf(str(urdf_path()))
    total = sum(inertia.mass for inertia in full.inertias)
    p = model.parameters()
    assert p.body_mass_kg + p.wheel_mass_kg == pytest.approx(total)
    assert p.wheel_radius_m == pytest.approx(0.10)
    assert p.wheel_separation_m == pytest.approx(0.38)
    assert 0.2 < p.com_distance_m < 0.4
    assert p.body_pitch_inertia_kg_m2 > 0 and p.yaw_inertia_kg_m2 > 0


def test_arms_forward_move_the_centre_of_mass_and_the_equilibrium(model):
    rest = model.parameters()
    forward = model.parameters(ARM_FORWARD)
    assert forward.body_com_base_m[0] > rest.body_com_base_m[0] + 0.01
    assert forward.equilibrium_pitch_rad < rest.equilibrium_pitch_rad - math.radians(1)
    assert forward.body_mass_kg == pytest.approx(rest.body_mass_kg)


def _planar_map(full, q, pitch, r):
    """Full velocity (free flyer in the base frame + joints) for unit x' and unit pitch rate
    with the wheels rolling without slipping."""
    t = np.zeros((full.nv, 2))
    c, s = math.cos(pitch), math.sin(pitch)
    t[0:3, 0] = [c, 0.0, s]  # world (1, 0, 0) in the pitched base frame
    t[4, 1] = 1.0  # pitch rate about base y
    for name in WHEEL_JOINTS:
        v = full.joints[full.getJointId(name)].idx_v
        t[v, 0] = 1.0 / r  # wheel angle is relative to the body: x'/r - pitch'
        t[v, 1] = -1.0
    return t


@pytest.mark.parametrize("posture", [{}, ARM_FORWARD])
def test_pendulum_matches_the_floating_base_dynamics(model, posture):
    p = model.parameters(posture)
    full = pin.buildModelFromUrdf(str(urdf_path()), pin.JointModelFreeFlyer())
    data = full.createData()

    def configuration(pitch):
        q = pin.neutral(full)
        q[2] = p.wheel_radius_m
        q[3:7] = [0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2)]
        for name, value in posture.items():
            q[full.joints[full.getJointId(name)].idx_q] = value
        return q

    pitch = p.equilibrium_pitch_rad
    t = _planar_map(full, configuration(pitch), pitch, p.wheel_radius_m)
    mass_full = pin.crba(full, data, configuration(pitch))
    mass_full = np.triu(mass_full) + np.triu(mass_full, 1).T
    planar = t.T @ mass_full @ t
    m, lever = p.body_mass_kg, p.com_distance_m
    expected = np.array([[m + p.wheel_mass_kg + p.wheel_spin_inertia_kg_m2 / p.wheel_radius_m**2,
                          m * lever], [m * lever, p.body_pitch_inertia_kg_m2 + m * lever**2]])
    np.testing.assert_allclose(planar, expected, rtol=1e-6, atol=1e-9)
    # Gravity: the generalised force on pitch is zero at the equilibrium and grows as M g lever d.
    eps = 1e-4
    forces = [float(-(t.T @ pin.computeGeneralizedGravity(full, data, configuration(pitch + d)))[1])
              for d in (-eps, 0.0, eps)]
    assert forces[1] == pytest.approx(0.0, abs=1e-6)
    assert (forces[2] - forces[0]) / (2 * eps) == pytest.approx(m * 9.81 * lever, rel=1e-3)


def test_pitch_dynamics_have_one_unstable_mode(model):
    a, b = model.parameters().pitch_dynamics()
    eig = np.sort(np.linalg.eigvals(a).real)
    assert eig[-1] > 3.0 and eig[0] == pytest.approx(-eig[-1])
    assert np.allclose(eig[1:3], 0.0)
    # Positive wheel torque drives the axle forward and pitches the body back.
    assert b[2, 0] > 0 > b[3, 0]


def test_bad_postures_rejected(model):
    with pytest.raises(BalanceModelError, match="unknown joint"):
        model.parameters({"tail_joint": 0.1})
    with pytest.raises(BalanceModelError, match="NaN"):
        model.parameters({"left_arm_tilt_joint": float("nan")})


def test_a_payload_at_the_hands_moves_the_centre_of_mass_and_the_equilibrium(model):
    """1.88 kg at 0.35 m ahead, 0.35 m up: the combined centre of mass by hand, the
    equilibrium leans back by several degrees and the inertias grow."""
    from ubot5_driver.balance_model import Payload

    rest = model.parameters()
    held = model.parameters(payload=Payload(1.88, (0.35, 0.0, 0.35)))
    expected = ((rest.body_mass_kg * rest.body_com_base_m + 1.88 * np.array([0.35, 0.0, 0.35]))
                / (rest.body_mass_kg + 1.88))
    assert held.body_mass_kg == pytest.approx(rest.body_mass_kg + 1.88)
    np.testing.assert_allclose(held.body_com_base_m, expected, atol=1e-12)
    assert held.equilibrium_pitch_rad == pytest.approx(-math.atan2(expected[0], expected[2]))
    assert held.equilibrium_pitch_rad < rest.equilibrium_pitch_rad - math.radians(4)
    assert held.yaw_inertia_kg_m2 > rest.yaw_inertia_kg_m2
    empty = model.parameters(payload=Payload(0.0, (0.35, 0.0, 0.35)))
    np.testing.assert_allclose(empty.body_com_base_m, rest.body_com_base_m)
    with pytest.raises(BalanceModelError):
        Payload(-1.0, (0.0, 0.0, 0.0))
    with pytest.raises(BalanceModelError):
        Payload(1.0, (0.0, math.nan, 0.0))
