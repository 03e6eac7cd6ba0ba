"""Best force, velocity and bumper postures; the bumper config; the node's ROS-free core."""

import importlib.util
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from ubot5_description.paths import urdf_path
from ubot5_force.arm_kinematics import forward_kinematics, load_arm
from ubot5_force.conditioning_node import SensingPostureServer, ServerSettings
from ubot5_force.posture_search import (
    BUMPER,
    DEFAULT_BUMPER_CONFIG,
    DEFAULT_MIN_SINGULAR_VALUE,
    BumperRestrictions,
    bumper_config,
    evaluate,
    hybrid_score,
    joint_grid,
    joint_values,
    load_bumper_config,
    search,
    search_best,
    search_bumper,
    write_bumper_config,
)

pin = pytest.importorskip("pinocchio")
FIVE_DEG = math.radians(5.0)


def _generator():
    """The description's constants, from the script that writes the URDF."""
    path = Path(__file__).resolve().parents[4] / "urdf" / "generate_ubot5_urdf.py"
    spec = importlib.util.spec_from_file_location("generate_ubot5_urdf", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class PinocchioArm:
    """Independent per-configuration reference: Pinocchio FK/Jacobian, explicit inverses."""

    def __init__(self, side):
        self.model = pin.buildModelFromUrdf(str(urdf_path()))
        self.data = self.model.createData()
        self.geom = load_arm(side)
        self.frame = self.model.getFrameId(self.geom.end_effector_frame)
        self.qi = [self.model.idx_qs[self.model.getJointId(n)] for n in self.geom.joint_names]
        self.vi = [self.model.idx_vs[self.model.getJointId(n)] for n in self.geom.joint_names]

    def __call__(self, arm_q):
        q = pin.neutral(self.model)
        q[self.qi] = arm_q
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        jac = pin.getFrameJacobian(self.model, self.data, self.frame,
                                   pin.LOCAL_WORLD_ALIGNED)[:3, self.vi]
        g = jac @ jac.T
        with np.errstate(divide="ignore"):  # P^T (J J^T) P, horizontal; inf if singular
            force_axes = 1 / np.sqrt(np.maximum(np.linalg.eigvalsh(g[:2, :2]), 0.0))
        sigma = np.linalg.svd(jac, compute_uv=False)[-1]
        velocity_axes = None
        if sigma > 1e-9:
            velocity_axes = 1 / np.sqrt(np.linalg.eigvalsh(np.linalg.inv(g)[:2, :2]))
        return (self.data.oMf[self.frame].translation.copy(), force_axes[0], velocity_axes,
                sigma)


def _grid(geom, resolution, fixed=None):
    axes = joint_grid(geom, resolution, fixed)
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=-1)


@pytest.fixture(scope="module")
def full_search():
    geom = load_arm("right")
    return search_best(geom, FIVE_DEG)  # its time: scripts/experiment conditioning


def test_joint_values_cover_the_limits_with_the_resolution():
    values = joint_values(-math.pi / 2, math.pi, FIVE_DEG)
    assert values[0] == -math.pi / 2 and values[-1] == math.pi
    assert np.all(np.diff(values) <= FIVE_DEG + 1e-12) and np.all(np.diff(values) > 0)
    assert np.any(np.abs(values) < 1e-15)
    assert len(joint_values(-0.35, math.pi / 2, FIVE_DEG)) == 24
    with pytest.raises(ValueError):
        joint_values(0, 1, 0.0)
    with pytest.raises(ValueError, match="outside its limits"):
        joint_grid(load_arm("right"), FIVE_DEG, {"pan": 2.0})


def test_full_five_degree_search_finds_the_straight_vertical_arm(full_search):
    result = full_search
    geom = load_arm("right")
    force = result["force"]
    assert force.evaluated == 55 * 24 * 37 * 37
    # A straight arm hanging down: tilt and pan each move the end-effector by the full reach
    # horizontally, so the largest horizontal force per unit torque is 1 / reach.
    assert force.score == pytest.approx(1 / geom.reach, rel=1e-6)
    assert force.major_axis == force.score == force.force_major
    offset = force.end_effector - geom.shoulder
    assert abs(offset[2]) == pytest.approx(geom.reach, abs=1e-5)
    assert np.hypot(offset[0], offset[1]) < 1e-5
    velocity = result["velocity"]
    assert velocity.sigma_min >= DEFAULT_MIN_SINGULAR_VALUE
    assert velocity.score == velocity.velocity_major < 0.05  # folded: close to the shoulder
    assert np.linalg.norm(velocity.end_effector - geom.shoulder) < 0.1


@pytest.mark.parametrize("side", ["right", "left"])
def test_search_matches_a_per_configuration_pinocchio_brute_force(side):
    reference = PinocchioArm(side)
    resolution = math.radians(30)
    grid = _grid(reference.geom, resolution)
    forces, velocities = [], []
    for q in grid:
        _, f, v, sigma = reference(q)
        forces.append(f)
        velocities.append(v[0] if v is not None and sigma >= DEFAULT_MIN_SINGULAR_VALUE
                          else np.inf)
    forces, velocities = np.array(forces), np.array(velocities)
    result = search_best(reference.geom, resolution)
    assert result["force"].score == pytest.approx(forces.min(), rel=1e-9)
    assert result["velocity"].score == pytest.approx(velocities.min(), rel=1e-9)
    for mode, values in (("force", forces), ("velocity", velocities)):
        chosen = np.all(np.abs(grid - result[mode].positions_rad) < 1e-12, axis=1)
        assert chosen.sum() == 1 and values[chosen][0] == pytest.approx(values.min(), rel=1e-9)


def test_without_the_singularity_guard_the_velocity_criterion_degenerates():
    geom = load_arm("right")
    unguarded = search_best(geom, math.radians(10), velocity_min_singular_value=0.0)["velocity"]
    assert unguarded.score < 1e-4 and unguarded.sigma_min < 1e-4
    guarded = search_best(geom, math.radians(10), velocity_min_singular_value=0.02)["velocity"]
    assert guarded.sigma_min >= 0.02 and guarded.score > 0.02


RESTRICTIONS = [
    BumperRestrictions(),
    BumperRestrictions(min_height_above_ground_m=0.45, front_margin_m=0.02, max_ahead_m=0.10),
    BumperRestrictions(max_height_above_shoulder_m=None, twist_rad=0.0, force_weight=0.8),
    BumperRestrictions(min_height_above_ground_m=0.25, max_height_above_shoulder_m=-0.2,
                       front_margin_m=0.15, max_ahead_m=0.30, twist_rad=0.3, pan_rad=0.1,
                       force_weight=0.3),
]


@pytest.mark.parametrize("restrictions", RESTRICTIONS)
def test_bumper_posture_honours_the_restrictions_and_is_optimal(restrictions):
    """Checked against Pinocchio positions and the description's own constants."""
    gen = _generator()
    ground_z = -gen.WHEEL_RADIUS_M
    body_front = max(gen.CHASSIS_SIZE_M[0] / 2, gen.TRUNK_SIZE_M[0] / 2, gen.WHEEL_RADIUS_M)
    shoulder_z = gen.TRUNK_JOINT_HEIGHT_M + gen.SHOULDER_HEIGHT_M
    reference = PinocchioArm("right")
    resolution = math.radians(5)
    posture = search_bumper(reference.geom, restrictions, resolution)

    def feasible(position):
        ahead = position[0] - body_front
        ok = (position[2] - ground_z >= restrictions.min_height_above_ground_m
              and restrictions.front_margin_m <= ahead <= restrictions.max_ahead_m)
        if restrictions.max_height_above_shoulder_m is not None:
            ok = ok and position[2] - shoulder_z <= restrictions.max_height_above_shoulder_m
        return ok

    position, force, velocity, sigma = reference(posture.positions_rad)
    assert feasible(position)
    assert posture.positions_rad[1] == restrictions.pan_rad
    assert posture.positions_rad[2] == restrictions.twist_rad
    # The hybrid score, recomputed independently over the feasible grid.
    rows = []
    for q in _grid(reference.geom, resolution, {"pan": restrictions.pan_rad,
                                                "twist": restrictions.twist_rad}):
        p, f, v, s = reference(q)
        if feasible(p) and v is not None and s >= DEFAULT_MIN_SINGULAR_VALUE:
            rows.append((f, v[0]))
    rows = np.array(rows)
    assert len(rows) == posture.extra["feasible_configurations"]
    w = restrictions.force_weight
    scores = np.maximum((rows[:, 0] / rows[:, 0].min()) ** (2 * w),
                        (rows[:, 1] / rows[:, 1].min()) ** (2 * (1 - w)))
    assert posture.score == pytest.approx(scores.min(), rel=1e-9)
    expected = max((force / rows[:, 0].min()) ** (2 * w), (velocity[0] / rows[:, 1].min())
                   ** (2 * (1 - w)))
    assert expected == pytest.approx(posture.score, rel=1e-9)


def test_tighter_restrictions_move_the_bumper_posture():
    geom = load_arm("right")
    loose = search_bumper(geom, BumperRestrictions(), FIVE_DEG)
    ahead = loose.end_effector[0] - geom.body_front_x
    tight = search_bumper(geom, BumperRestrictions(front_margin_m=ahead + 0.03), FIVE_DEG)
    assert tight.end_effector[0] - geom.body_front_x >= ahead + 0.03
    assert tight.score >= 1.0 and loose.score >= 1.0


def test_impossible_restrictions_are_an_error():
    geom = load_arm("right")
    with pytest.raises(ValueError, match="no right arm configuration"):
        search_bumper(geom, BumperRestrictions(min_height_above_ground_m=2.0), FIVE_DEG)
    with pytest.raises(ValueError):
        search_bumper(geom, BumperRestrictions(front_margin_m=0.3, max_ahead_m=0.1))
    with pytest.raises(ValueError):
        search_bumper(geom, BumperRestrictions(force_weight=1.5))
    with pytest.raises(ValueError, match="mode"):
        search(geom, "torque")
    with pytest.raises(ValueError, match="coarser"):
        search_best(geom, math.radians(0.5))


def test_hybrid_score_is_dimensionless_and_balanced():
    rng = np.random.default_rng(0)
    f, v = rng.uniform(2, 10, 100), rng.uniform(0.1, 0.4, 100)
    base = hybrid_score(f, v, f.min(), v.min())
    assert np.allclose(hybrid_score(9.81 * f, 1000 * v, 9.81 * f.min(), 1000 * v.min()), base)
    assert np.allclose(base, np.maximum(f / f.min(), v / v.min()))
    assert base.min() >= 1.0
    assert np.argmin(hybrid_score(f, v, f.min(), v.min(), 1.0)) == np.argmin(f)
    assert np.argmin(hybrid_score(f, v, f.min(), v.min(), 0.0)) == np.argmin(v)
    assert hybrid_score([np.inf], [0.2], 1.0, 0.1)[0] == np.inf


def test_bumper_config_round_trip_and_mirrored_arms(tmp_path):
    geom = load_arm("right")
    posture = search_bumper(geom, BumperRestrictions(), FIVE_DEG)
    path = write_bumper_config(tmp_path / "bumper.yaml", bumper_config(posture,
                                                                        produced_by="test"))
    angles = load_bumper_config(path)
    left, right = load_arm("left"), load_arm("right")
    assert list(angles) == list(left.joint_names) + list(right.joint_names)
    q_left = np.array([angles[n] for n in left.joint_names])
    q_right = np.array([angles[n] for n in right.joint_names])
    assert np.array_equal(q_left, posture.positions_rad) and np.array_equal(q_left, q_right)
    p_left, p_right = forward_kinematics(left, q_left), forward_kinematics(right, q_right)
    assert np.allclose(p_left * [1, -1, 1], p_right)  # mirrored postures
    assert p_left[1] > left.shoulder[1]  # twisted outward: left arm further left
    with pytest.raises(ValueError):
        bumper_config(search(geom, "force", math.radians(30)))


def test_committed_bumper_config_is_current():
    """The config the navigator reads is what the search gives for its recorded settings."""
    import yaml

    data = yaml.safe_load(DEFAULT_BUMPER_CONFIG.read_text())["bumper_posture"]
    made = data["produced_by"]
    restrictions = BumperRestrictions(**data["restrictions"])
    posture = search_bumper(load_arm(made["searched_arm"]), restrictions,
                            made["resolution_rad"],
                            min_singular_value=made["min_singular_value_m_per_rad"])
    assert np.allclose(data["right"]["positions_rad"], posture.positions_rad, atol=1e-12)
    assert np.allclose(data["left"]["positions_rad"], posture.positions_rad, atol=1e-12)
    assert data["scores"]["hybrid_score"] == pytest.approx(posture.score, rel=1e-9)
    assert restrictions.twist_rad == pytest.approx(0.1)


def test_evaluate_reports_consistent_axes():
    geom = load_arm("left")
    q = np.random.default_rng(1).uniform(geom.lower, geom.upper, (500, 4))
    values = evaluate(geom, q)
    assert np.all(values["force_major"] >= values["force_minor"])
    assert np.all(values["velocity_major"] >= values["velocity_minor"])
    # Duality within a plane: the force ellipse is at least as long as 1 / velocity minor.
    assert np.all(values["force_major"] * values["velocity_major"] >= 1 - 1e-9)


def test_service_core_answers_and_refuses():
    server = SensingPostureServer(replace(ServerSettings(), resolution_rad=math.radians(20)))
    good = server.answer("left", "force", (0.0, 0.0, 0.0), 0.0)
    assert good.success, good.message
    assert list(good.joint_names) == list(load_arm("left").joint_names)
    expected = search(load_arm("left"), "force", math.radians(20))
    assert np.allclose(good.positions_rad, expected.positions_rad)
    assert good.score == pytest.approx(expected.score) and good.major_axis >= good.minor_axis
    again = server.answer("left", "velocity", (0.0, 0.0, 0.0), 0.0)
    assert again.success and "cached" in again.message
    bumper = server.answer("right", BUMPER, (0.0, 0.0, 5.0), math.radians(10))
    assert bumper.success and bumper.positions_rad[2] == pytest.approx(0.1)
    assert bumper.major_axis == pytest.approx(
        search_bumper(load_arm("right"), resolution=math.radians(10)).force_major)
    for args in (("middle", "force", (0, 0, 0), 0.0), ("left", "torque", (0, 0, 0), 0.0),
                 ("left", "force", (0, 0, math.nan), 0.0), ("left", "force", (0, 0, 0), -1.0),
                 ("left", "force", (0, 0, 0), 1e-4)):
        answer = server.answer(*args)
        assert not answer.success and answer.message and not answer.positions_rad
    strict = SensingPostureServer(replace(ServerSettings(), bumper=BumperRestrictions(
        min_height_above_ground_m=3.0)))
    refused = strict.answer("right", BUMPER, (0, 0, 0), math.radians(10))
    assert not refused.success and "restrictions" in refused.message


def test_navigator_reads_the_committed_config():
    angles = load_bumper_config()
    committed = load_bumper_config(DEFAULT_BUMPER_CONFIG)
    assert angles == committed and len(angles) == 8
    assert angles["left_arm_twist_joint"] == angles["right_arm_twist_joint"] == 0.1
