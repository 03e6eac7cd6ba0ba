"""Closed-form arm kinematics against Pinocchio, finite differences and the planar IK."""

import math
from pathlib import Path

import numpy as np
import pytest
from ubot5_description.paths import urdf_path
from ubot5_force.arm_kinematics import (
    SIDES,
    elbow_position,
    fk_and_jacobian,
    forward_kinematics,
    jacobian,
    load_arm,
    planar_ik,
    within_limits,
)

pin = pytest.importorskip("pinocchio")
MIRROR = np.diag([1.0, -1.0, 1.0])


@pytest.fixture(scope="module")
def model():
    m = pin.buildModelFromUrdf(str(urdf_path()))
    return m, m.createData()


def _rz(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("side", SIDES)
def test_jacobian_and_fk_match_pinocchio(model, side):
    m, d = model
    geom = load_arm(side)
    frame = m.getFrameId(geom.end_effector_frame)
    assert frame < len(m.frames)
    q_idx = [m.idx_qs[m.getJointId(n)] for n in geom.joint_names]
    v_idx = [m.idx_vs[m.getJointId(n)] for n in geom.joint_names]
    trunk_q = m.idx_qs[m.getJointId("trunk_joint")]
    rng = np.random.default_rng(4)
    worst = 0.0
    for trial in range(200):
        q = pin.randomConfiguration(m)  # wheels, trunk and the other arm random too
        if trial < 20:
            q[trunk_q] = 0.0
        arm = rng.uniform(geom.lower, geom.upper)
        q[q_idx] = arm
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        expected_j = pin.getFrameJacobian(m, d, frame, pin.LOCAL_WORLD_ALIGNED)[:3, v_idx]
        rot = _rz(q[trunk_q])  # the trunk yaws about the base z axis
        position, jac = fk_and_jacobian(geom, arm)
        worst = max(worst, np.abs(rot @ jac - expected_j).max(),
                    np.abs(rot @ position - d.oMf[frame].translation).max())
        also = pin.computeFrameJacobian(m, d, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3, v_idx]
        worst = max(worst, np.abs(rot @ jac - also).max())
    assert worst < 1e-9


@pytest.mark.parametrize("side", SIDES)
def test_vectorised_over_any_batch_shape(side):
    geom = load_arm(side)
    rng = np.random.default_rng(1)
    q = rng.uniform(geom.lower, geom.upper, size=(5, 7, 4))
    jac = jacobian(geom, q)
    assert jac.shape == (5, 7, 3, 4)
    assert forward_kinematics(geom, q).shape == (5, 7, 3)
    assert np.allclose(jac[3, 2], jacobian(geom, q[3, 2]), atol=1e-15)


@pytest.mark.parametrize("side", SIDES)
def test_jacobian_matches_finite_differences(side):
    geom = load_arm(side)
    rng = np.random.default_rng(2)
    q = rng.uniform(geom.lower, geom.upper, size=(50, 4))
    h = 1e-6
    numeric = np.stack([(forward_kinematics(geom, q + h * e) - forward_kinematics(geom, q - h * e))
                        / (2 * h) for e in np.eye(4)], axis=-1)
    assert np.abs(numeric - jacobian(geom, q)).max() < 1e-8


def test_right_arm_is_the_mirror_of_the_left():
    left, right = load_arm("left"), load_arm("right")
    q = np.random.default_rng(3).uniform(left.lower, left.upper, size=(100, 4))
    assert np.allclose(forward_kinematics(left, q) @ MIRROR, forward_kinematics(right, q),
                       atol=1e-14)
    assert np.allclose(MIRROR @ jacobian(left, q), jacobian(right, q), atol=1e-14)


def test_joint_conventions_of_the_description():
    """tilt + forward, pan + outward, twist + turns the bent forearm outward, elbow range."""
    for side in SIDES:
        geom = load_arm(side)
        hang = forward_kinematics(geom, [0, 0, 0, -math.pi / 2]) - geom.shoulder
        assert np.allclose(hang, [0, 0, -geom.reach], atol=1e-5)  # straight, hanging down
        bent = forward_kinematics(geom, [0, 0, 0, 0]) - geom.shoulder
        assert np.allclose(bent, [geom.forearm_length, 0, -geom.upper_arm_length], atol=1e-5)
        folded = forward_kinematics(geom, [0, 0, 0, math.pi / 2]) - geom.shoulder
        assert np.allclose(folded, [0, 0, geom.forearm_length - geom.upper_arm_length],
                           atol=1e-5)
        forward = forward_kinematics(geom, [0.3, 0, 0, -math.pi / 2]) - geom.shoulder
        assert forward[0] > 0.1
        outward = forward_kinematics(geom, [0, 0.3, 0, -math.pi / 2]) - geom.shoulder
        assert geom.sign * outward[1] > 0.1
        twisted = forward_kinematics(geom, [0, 0, 0.3, 0]) - geom.shoulder
        assert geom.sign * twisted[1] > 0.05
        # The elbow does not depend on the twist and lies on the straight arm's line.
        straight = forward_kinematics(geom, [0.4, 0.2, 0.0, -math.pi / 2]) - geom.shoulder
        elbow = elbow_position(geom, [0.4, 0.2, 0.7, 0.3]) - geom.shoulder
        assert np.allclose(elbow, straight * geom.upper_arm_length / geom.reach, atol=1e-5)


def test_constants_are_read_from_the_urdf(tmp_path):
    text = Path(urdf_path()).read_text()
    geom = load_arm("right")
    assert (geom.upper_arm_length, geom.forearm_length) == (0.22, 0.18)
    assert geom.ground_z == pytest.approx(-0.10) and geom.body_front_x == pytest.approx(0.10)
    changed = text.replace('<origin xyz="0 0 -0.22" rpy="0 -1.5708 0"/>',
                           '<origin xyz="0 0 -0.3" rpy="0 -1.5708 0"/>')
    assert changed != text
    path = tmp_path / "longer.urdf"
    path.write_text(changed)
    longer = load_arm("right", path)
    assert longer.upper_arm_length == pytest.approx(0.3)
    hang = forward_kinematics(longer, [0, 0, 0, -math.pi / 2]) - longer.shoulder
    assert hang[2] == pytest.approx(-0.48, abs=1e-5)


def test_a_chain_the_closed_form_cannot_represent_is_refused(tmp_path):
    text = Path(urdf_path()).read_text()
    marker = '<joint name="right_arm_pan_joint" type="revolute">'
    start = text.index(marker)
    end = text.index("</joint>", start)
    broken = text[:start] + text[start:end].replace('<axis xyz="-1 0 0"/>',
                                                    '<axis xyz="0 1 0"/>') + text[end:]
    assert broken != text
    path = tmp_path / "broken.urdf"
    path.write_text(broken)
    with pytest.raises(ValueError, match="right_arm_pan_joint axis"):
        load_arm("right", path)
    assert load_arm("left", path).side == "left"
    with pytest.raises(ValueError):
        load_arm("middle")


@pytest.mark.parametrize("pan,twist", [(0.0, 0.0), (0.0, 0.1), (0.0, -1.0), (0.3, 0.0)])
def test_planar_ik_round_trip(pan, twist):
    geom = load_arm("right")
    rng = np.random.default_rng(5)
    tilt = rng.uniform(geom.lower[0] + 0.01, geom.upper[0] - 0.01, 2000)
    elbow = rng.uniform(geom.lower[3] + 0.05, geom.upper[3], 2000)
    q = np.stack((tilt, np.full_like(tilt, pan), np.full_like(tilt, twist), elbow), axis=-1)
    offset = forward_kinematics(geom, q) - geom.shoulder
    t, e, ok = planar_ik(geom, offset[:, 0], offset[:, 2], pan, twist)
    assert ok.all()
    assert np.abs(t - tilt).max() < 1e-9 and np.abs(e - elbow).max() < 1e-9  # unique
    back = forward_kinematics(geom, np.stack((t, q[:, 1], q[:, 2], e), axis=-1))
    assert np.abs(back - geom.shoulder - offset).max() < 1e-9


def test_planar_ik_known_solutions_and_unreachable_targets():
    geom = load_arm("left")
    l1, l2 = geom.upper_arm_length, geom.forearm_length
    t, e, ok = planar_ik(geom, np.array([l2, l1, 0.0, 0.45, 0.01, -0.3]),
                         np.array([-l1, l2, -0.3, 0.0, 0.0, 0.1]))
    assert ok.tolist() == [True, True, True, False, False, False]
    # Exact up to the URDF's rounded elbow pitch (-1.5708 for -pi/2).
    assert np.allclose(t[:2], [0.0, math.pi / 2], atol=1e-5)
    assert np.allclose(e[:2], [0.0, 0.0], atol=1e-5)
    assert np.isnan(t[3:]).all() and np.isnan(e[3:]).all()
    assert within_limits(geom, [[t[2], 0, 0, e[2]]]).all()


def test_planar_ik_refuses_a_non_unique_map():
    with pytest.raises(ValueError, match="not unique"):
        planar_ik(load_arm("right"), 0.1, -0.2, pan=math.pi / 2)
