"""The URDF is the single description: PyBullet and Pinocchio must agree on it."""

import importlib.util
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet
import pytest
from ubot5_description.actuators import load_actuator_table
from ubot5_description.paths import actuators_path, urdf_path

ARM_JOINTS = {side: [f"{side}_arm_{j}_joint" for j in ("tilt", "pan", "twist", "elbow")]
              for side in ("left", "right")}


@pytest.fixture(scope="module")
def pinocchio_model():
    model = pin.buildModelFromUrdf(str(urdf_path()))
    return model, model.createData()


@pytest.fixture(scope="module")
def bullet():
    client = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(str(urdf_path()), useFixedBase=True,
                             flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
    yield client, body
    pybullet.disconnect(client)


def _bullet_joints(client, body):
    movable, links = {}, {}
    for j in range(pybullet.getNumJoints(body, physicsClientId=client)):
        info = pybullet.getJointInfo(body, j, physicsClientId=client)
        links[info[12].decode()] = j
        if info[2] != pybullet.JOINT_FIXED:
            movable[info[1].decode()] = j
    return movable, links


def _angle(model, q, joint_name):
    """Joint angle [rad]; Pinocchio stores continuous (wheel) joints as (cos, sin)."""
    jid = model.getJointId(joint_name)
    i = model.idx_qs[jid]
    if model.nqs[jid] == 2:
        return float(np.arctan2(q[i + 1], q[i]))
    return float(q[i])


def test_committed_urdf_matches_generator():
    generator_path = Path(__file__).resolve().parents[1] / "urdf" / "generate_ubot5_urdf.py"
    spec = importlib.util.spec_from_file_location("generate_ubot5_urdf", generator_path)
    generator = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generator)
    assert urdf_path().read_text() == generator.generate(), "run urdf/generate_ubot5_urdf.py"


def test_eleven_actuated_joints_with_actuator_parameters(pinocchio_model, bullet):
    model, _ = pinocchio_model
    names = [model.names[i] for i in range(1, model.njoints)]
    assert len(names) == 11
    assert set(names) == set(load_actuator_table(actuators_path()).joint_names)
    movable, links = _bullet_joints(*bullet)
    assert set(movable) == set(names)
    assert {"left_end_effector", "right_end_effector", "base_footprint"} <= set(links)


def test_forearm_shorter_than_upper_arm_and_elbow_range(pinocchio_model):
    model, data = pinocchio_model
    q = pin.neutral(model)
    for side, joints in ARM_JOINTS.items():
        elbow = model.getJointId(joints[3])
        assert model.lowerPositionLimit[model.idx_qs[elbow]] == pytest.approx(-np.pi / 2)
        assert model.upperPositionLimit[model.idx_qs[elbow]] == pytest.approx(np.pi / 2)
        pin.framesForwardKinematics(model, data, q)
        shoulder = data.oMi[model.getJointId(joints[0])].translation
        elbow_pos = data.oMi[elbow].translation
        hand = data.oMf[model.getFrameId(f"{side}_end_effector")].translation
        assert np.linalg.norm(hand - elbow_pos) < np.linalg.norm(elbow_pos - shoulder)


def test_plausible_masses(pinocchio_model):
    model, _ = pinocchio_model
    total = sum(inertia.mass for inertia in model.inertias)
    assert 12.0 < total < 30.0
    assert all(inertia.mass > 0 for inertia in model.inertias[1:])


def test_forward_kinematics_and_arm_jacobians_agree(pinocchio_model, bullet):
    model, data = pinocchio_model
    client, body = bullet
    movable, links = _bullet_joints(client, body)
    bullet_order = sorted(movable, key=movable.get)
    pin.seed(7)
    for _ in range(20):
        q = pin.randomConfiguration(model)
        q_bullet = [_angle(model, q, name) for name in bullet_order]
        for name, angle in zip(bullet_order, q_bullet):
            pybullet.resetJointState(body, movable[name], angle, physicsClientId=client)
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        for side, joints in ARM_JOINTS.items():
            frame = model.getFrameId(f"{side}_end_effector")
            state = pybullet.getLinkState(body, links[f"{side}_end_effector"],
                                          computeForwardKinematics=True, physicsClientId=client)
            np.testing.assert_allclose(state[4], data.oMf[frame].translation, atol=1e-6)
            jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
            arm_cols = [model.idx_vs[model.getJointId(j)] for j in joints]
            linear, _ = pybullet.calculateJacobian(
                body, links[f"{side}_end_effector"], [0.0, 0.0, 0.0], q_bullet,
                [0.0] * len(q_bullet), [0.0] * len(q_bullet), physicsClientId=client)
            linear = np.array(linear)
            bullet_cols = [bullet_order.index(j) for j in joints]
            np.testing.assert_allclose(linear[:, bullet_cols], jac[:, arm_cols], atol=1e-6)


def test_joint_conventions_positive_tilt_swings_forward(pinocchio_model):
    model, data = pinocchio_model
    for side, joints in ARM_JOINTS.items():
        frame = model.getFrameId(f"{side}_end_effector")
        q = pin.neutral(model)
        q[model.idx_qs[model.getJointId(joints[3])]] = -np.pi / 2  # straight arm
        pin.framesForwardKinematics(model, data, q)
        hanging = data.oMf[frame].translation.copy()
        q[model.idx_qs[model.getJointId(joints[0])]] = 0.3
        pin.framesForwardKinematics(model, data, q)
        assert data.oMf[frame].translation[0] > hanging[0] + 0.05
        q[model.idx_qs[model.getJointId(joints[0])]] = 0.0
        q[model.idx_qs[model.getJointId(joints[1])]] = 0.3  # pan outward
        pin.framesForwardKinematics(model, data, q)
        outward = np.sign(hanging[1])
        assert outward * (data.oMf[frame].translation[1] - hanging[1]) > 0.05


def test_configured_gains_policy(tmp_path, monkeypatch):
    """An explicit gains file must load; the default one falls back to nominal with a warning."""
    import pytest
    from ubot5_description import joint_torque_gains as g

    good = tmp_path / "good.yaml"
    good.write_text("joint_torque_gains:\n  joints:\n    right_arm_tilt_joint: {gain: 1.1}\n")
    explicit = g.load_configured_gains(str(good))
    assert explicit.gains == {"right_arm_tilt_joint": {"gain": 1.1}}
    assert explicit.source == str(good) and explicit.warning is None
    with pytest.raises(g.GainsFileError):
        g.load_configured_gains(str(tmp_path / "missing.yaml"))
    bad = tmp_path / "bad.yaml"
    bad.write_text("joint_torque_gains: {joints: {right_arm_tilt_joint: {gain: -1}}}\n")
    with pytest.raises(g.GainsFileError, match="must be > 0"):
        g.load_configured_gains(str(bad))
    monkeypatch.setattr(g, "default_gains_path", lambda: None)
    absent = g.load_configured_gains("")
    assert absent.gains is None and "nominal" in absent.warning
    monkeypatch.setattr(g, "default_gains_path", lambda: bad)
    unreadable = g.load_configured_gains("")
    assert unreadable.gains is None and "must be > 0" in unreadable.warning
    monkeypatch.setattr(g, "default_gains_path", lambda: good)
    assert g.load_configured_gains("").gains == explicit.gains
