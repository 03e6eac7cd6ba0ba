"""The rubber end-effector contact: Hertz physics, its linear PyBullet equivalent, the seeded
draw, and that the simulator's parameters reach PyBullet and behave on contact."""

import copy
import math

import numpy as np
import pybullet
import pytest
from ubot5_sim.contact_model import (
    ContactModelError,
    LinearContact,
    RubberBall,
    draw_end_effector_contacts,
    equivalent_linear_stiffness_n_per_m,
    hertz_peak_force_n,
    hertz_secant_stiffness_n_per_m,
    linear_contact_for,
    restitution_damping_n_s_per_m,
)
from ubot5_sim.hardware_truth import load_truth_config
from ubot5_sim.pybullet_world import WallSegment
from ubot5_sim.simulator import SimConfig, Ubot5Simulator

BALL = RubberBall(youngs_modulus_pa=2.5e6, poisson_ratio=0.5, radius_m=0.04, restitution=0.7)


def test_hertz_constant_and_peak_force_by_hand():
    # K = 4/3 E / (1 - nu^2) sqrt(R) = 4/3 * 3.333e6 * 0.2
    assert BALL.hertz_constant_n_per_m1_5 == pytest.approx(8.889e5, rel=1e-3)
    k = BALL.hertz_constant_n_per_m1_5
    # Energy balance: 1/2 m v^2 = 2/5 K delta^2.5 at the peak, F = K delta^1.5.
    m, v = 0.8, 0.3
    delta = (1.25 * m * v**2 / k) ** 0.4
    assert hertz_peak_force_n(k, m, v) == pytest.approx(k * delta**1.5, rel=1e-9)
    assert hertz_secant_stiffness_n_per_m(k, 10.0) == pytest.approx(
        10.0 / (10.0 / k) ** (2 / 3), rel=1e-9)


def test_linear_equivalent_has_the_hertz_peak_and_depends_weakly_on_the_reference():
    k_h = BALL.hertz_constant_n_per_m1_5
    k = equivalent_linear_stiffness_n_per_m(k_h, 1.0, 0.25)
    assert 0.25 * math.sqrt(k * 1.0) == pytest.approx(hertz_peak_force_n(k_h, 1.0, 0.25))
    # A factor 2 in m v^2 changes it by 2^0.2.
    assert equivalent_linear_stiffness_n_per_m(k_h, 2.0, 0.25) / k == pytest.approx(2**0.2)
    # Of the order of the Hertz secant stiffness at grasp forces (10-20 N).
    assert 1.0 < k / hertz_secant_stiffness_n_per_m(k_h, 20.0) < 2.5


@pytest.mark.parametrize("restitution", [0.5, 0.7, 0.9])
def test_damper_gives_the_restitution_of_a_linear_contact(restitution):
    k, m = 4e4, 1.0
    d = restitution_damping_n_s_per_m(k, m, restitution)
    # Integrate the mass on the spring-damper until it leaves the contact.
    dt, x, v = 1e-6, 0.0, -1.0
    while True:
        a = (-k * x - d * v) / m
        v += a * dt
        x += v * dt
        if x > 0:
            break
    assert v == pytest.approx(restitution, abs=5e-3)


@pytest.mark.parametrize("kwargs, match", [
    ({"youngs_modulus_pa": 0.0}, "modulus"),
    ({"poisson_ratio": 0.6}, "Poisson"),
    ({"restitution": 1.0}, "restitution"),
    ({"radius_m": math.nan}, "finite"),
])
def test_bad_rubber_rejected(kwargs, match):
    values = {"youngs_modulus_pa": 2e6, "poisson_ratio": 0.5, "radius_m": 0.04,
              "restitution": 0.7, **kwargs}
    with pytest.raises(ContactModelError, match=match):
        RubberBall(**values)


def test_bad_linear_contact_and_reference_rejected():
    with pytest.raises(ContactModelError):
        LinearContact(-1.0, 10.0)
    with pytest.raises(ContactModelError):
        LinearContact(1e4, math.inf)
    with pytest.raises(ContactModelError):
        linear_contact_for(BALL, 0.0, 0.2)


def test_draw_is_seeded_within_the_configured_ranges():
    config = load_truth_config()
    section = config["end_effector_rubber"]
    draws = [draw_end_effector_contacts(seed, config, 0.04) for seed in range(10)]
    assert draw_end_effector_contacts(3, config, 0.04) == draws[3]
    moduli = [d[arm][0].youngs_modulus_pa for d in draws for arm in ("left", "right")]
    assert min(moduli) >= section["youngs_modulus_pa"][0]
    assert max(moduli) <= section["youngs_modulus_pa"][1]
    assert len(set(moduli)) == 20
    for d in draws:
        for ball, contact in d.values():
            assert 2e4 < contact.stiffness_n_per_m < 8e4  # solid rubber, r 0.04 m
            assert contact == linear_contact_for(ball, section["reference_mass_kg"],
                                                 section["reference_speed_m_s"])


def test_missing_or_bad_rubber_section_rejected():
    config = copy.deepcopy(load_truth_config())
    config["end_effector_rubber"]["restitution"] = [0.8, 0.6]
    with pytest.raises(ContactModelError, match="invalid range"):
        draw_end_effector_contacts(0, config, 0.04)
    del config["end_effector_rubber"]
    with pytest.raises(ContactModelError, match="end_effector_rubber"):
        draw_end_effector_contacts(0, config, 0.04)


def test_sim_config_rejects_bad_contact_values():
    for bad in (0.0, -5.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="end_effector_contact_stiffness"):
            SimConfig(end_effector_contact_stiffness_n_per_m=bad)
        with pytest.raises(ValueError, match="end_effector_contact_damping"):
            SimConfig(end_effector_contact_damping_n_s_per_m=bad)


def test_contact_reaches_pybullet_friction_unchanged_and_reset_redraws():
    sim = Ubot5Simulator(SimConfig(seed=0))
    try:
        for arm, link in (("left", "left_end_effector"), ("right", "right_end_effector")):
            contact = sim.end_effector_contact[arm]
            assert sim.world.link_contact(link) == pytest.approx(
                (contact.stiffness_n_per_m, contact.damping_n_s_per_m))
            assert sim.world.link_friction(link) == pytest.approx(1.0)
        assert sim.end_effector_rubber["left"].radius_m == pytest.approx(0.04)
        # Other links stay rigid.
        assert sim.world.link_contact("right_forearm_link") == (-1.0, -1.0)
        before = sim.end_effector_contact["right"]
        sim.reset(seed=5)
        assert sim.end_effector_contact["right"] != before
        assert sim.world.link_contact("right_end_effector")[0] == pytest.approx(
            sim.end_effector_contact["right"].stiffness_n_per_m)
    finally:
        sim.close()


def test_override_reaches_pybullet_and_damping_follows_the_restitution():
    sim = Ubot5Simulator(SimConfig(seed=0, end_effector_contact_stiffness_n_per_m=2e4))
    try:
        ball = sim.end_effector_rubber["right"]
        d = restitution_damping_n_s_per_m(2e4, 1.0, ball.restitution)
        assert sim.world.link_contact("right_end_effector") == pytest.approx((2e4, d))
        sim.reset()  # a reset rebuilds the world: the override stays
        assert sim.world.link_contact("right_end_effector") == pytest.approx((2e4, d))
    finally:
        sim.close()
    sim = Ubot5Simulator(SimConfig(end_effector_contact_stiffness_n_per_m=3e4,
                                   end_effector_contact_damping_n_s_per_m=12.0))
    try:
        assert sim.world.link_contact("left_end_effector") == pytest.approx((3e4, 12.0))
    finally:
        sim.close()


def test_end_effector_pressed_on_a_wall_rests_without_jitter_or_sinking():
    """The arm in position hold presses its end-effector on a wall (stand): the contact
    force settles, the sphere's penetration is about F / k (no sinking), no chatter."""
    sim = Ubot5Simulator(SimConfig(seed=0))
    try:
        sim.spawn_walls([WallSegment(0.35, -0.5, 0.35, 0.5)], thickness_m=0.05, height_m=0.8)
        sim.command_positions(["right_arm_tilt_joint", "right_arm_elbow_joint"], [0.9, -1.0])
        sim.step(3000)
        forces, depths = [], []
        for _ in range(1000):
            sim.step(1)
            contacts = [c for c in sim.world.contacts_with_robot()
                        if c[0] == "right_end_effector"]
            forces.append(sum(c[3] for c in contacts))
            centre_x = sim.world.link_pose("right_end_effector")[0][0]
            depths.append(centre_x + 0.04 - (0.35 - 0.025))
        forces, depths = np.array(forces), np.array(depths)
        k = sim.end_effector_contact["right"].stiffness_n_per_m
        assert forces.min() > 1.0  # stays in contact
        assert forces.std() < 0.05 * forces.mean() + 0.1
        assert depths.mean() == pytest.approx(forces.mean() / k, rel=0.1)
        assert np.ptp(depths) < 2e-4
    finally:
        sim.close()


def test_pybullet_contact_api_is_per_link():
    """Guards the getDynamicsInfo indices the world reads (8: damping, 9: stiffness)."""
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.createMultiBody(
            1.0, pybullet.createCollisionShape(pybullet.GEOM_SPHERE, radius=0.04,
                                               physicsClientId=client),
            physicsClientId=client)
        pybullet.changeDynamics(body, -1, contactStiffness=123.0, contactDamping=4.5,
                                physicsClientId=client)
        info = pybullet.getDynamicsInfo(body, -1, physicsClientId=client)
        assert (info[9], info[8]) == (123.0, 4.5)
    finally:
        pybullet.disconnect(client)
