import math

import numpy as np
import pytest
from ubot5_grasp.contact_estimate import (
    ContactEstimateError,
    estimate_contact,
    force_normal,
    horizontal_unit,
)

RNG = np.random.default_rng(3)
CENTER = np.array([0.27, 0.01, 0.45])
RHO = 0.14  # end-effector centres lie this far from the axis (object radius + sphere)
SPHERE = 0.04


def _on_circle(theta):
    return CENTER + RHO * np.array([math.cos(theta), math.sin(theta), 0.0])


def _angle_between_deg(a, b):
    # atan2 of |a x b| and a . b: acos near 1 resolves no better than ~1e-6 deg, the
    # tolerance the tests below ask for.
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b)))


def test_synthetic_probe_mean_of_the_extremes_gives_the_contact_and_normal():
    """Friction stops the end-effector either side of the minimum-energy point (the point of
    the surface nearest the equilibrium); the mean of the two extremes recovers it."""
    for _ in range(30):
        theta = RNG.uniform(0.5, 2.6)
        depth = 0.02
        equilibrium = CENTER + (RHO - depth) * np.array([math.cos(theta), math.sin(theta), 0])
        half_spread = RNG.uniform(0.05, 0.25)  # friction: +-3..14 deg around the minimum
        recorded = [_on_circle(theta + half_spread), _on_circle(theta - half_spread)]
        est = estimate_contact(recorded, equilibrium, SPHERE)
        true_inward = -np.array([math.cos(theta), math.sin(theta), 0.0])
        assert _angle_between_deg(est.normal, true_inward) < 1e-6
        assert _angle_between_deg(est.displacement_normal, true_inward) < 1e-6
        assert est.theta_rad == pytest.approx(theta)
        # The mean of two chord ends lies inside the circle by RHO (1 - cos(half spread)).
        expected_inset = RHO * (1 - math.cos(half_spread))
        assert np.linalg.norm(est.end_effector_m - _on_circle(theta)) == pytest.approx(
            expected_inset, rel=1e-6)
        assert np.allclose(est.contact_point_m, est.end_effector_m + SPHERE * est.normal)
        assert est.spread_m == pytest.approx(2 * RHO * math.sin(half_spread), rel=1e-6)


def test_asymmetric_extremes_tilt_the_thesis_normal_but_not_the_chord_normal():
    """Friction stops the end-effector unevenly: the mean sits beside the minimum-energy
    point. The thesis's normal tilts by about atan(offset / deflection); the chord's does not
    (for a cylinder it is the normal at the chord's middle)."""
    theta = 1.6
    equilibrium = CENTER + (RHO - 0.02) * np.array([math.cos(theta), math.sin(theta), 0.0])
    previous = 0.0
    for asym in (0.02, 0.05, 0.1):
        recorded = [_on_circle(theta + 0.2 + asym), _on_circle(theta - 0.2 + asym)]
        est = estimate_contact(recorded, equilibrium, SPHERE)
        thesis_error = _angle_between_deg(est.displacement_normal,
                                          -np.array([math.cos(theta), math.sin(theta), 0]))
        chord_true = -np.array([math.cos(theta + asym), math.sin(theta + asym), 0.0])
        assert thesis_error > previous
        previous = thesis_error
        assert _angle_between_deg(est.chord_normal, chord_true) < 1e-6
        assert est.theta_rad == pytest.approx(theta + asym)
    assert previous > 20.0  # 0.1 rad (1.4 cm) beside a 2 cm deflection


def test_a_short_chord_falls_back_to_the_thesis_normal():
    theta = 1.0
    equilibrium = CENTER + (RHO - 0.02) * np.array([math.cos(theta), math.sin(theta), 0.0])
    recorded = [_on_circle(theta + 0.01), _on_circle(theta - 0.01)]  # 2.8 mm apart
    est = estimate_contact(recorded, equilibrium, SPHERE, min_chord_m=0.01)
    assert est.chord_normal is None
    assert np.allclose(est.normal, est.displacement_normal)
    est = estimate_contact(recorded, equilibrium, SPHERE, min_chord_m=0.001, use_chord=False)
    assert est.chord_normal is not None
    assert np.allclose(est.normal, est.displacement_normal)


def test_force_normal_is_minus_the_mean_force_horizontal():
    true_inward = np.array([0.0, -1.0, 0.0])
    forces = [-5.0 * true_inward + np.array([0.0, 0.0, -3.0]) + RNG.normal(0, 0.3, 3)
              for _ in range(200)]
    n = force_normal(forces)
    assert _angle_between_deg(n, true_inward) < 2.0
    assert n[2] == 0.0
    assert force_normal([[0.1, 0.0, 9.0]]) is None  # only vertical: no direction
    assert force_normal([]) is None


def test_estimate_includes_the_force_normal_when_given():
    equilibrium = CENTER + np.array([0.0, RHO - 0.02, 0.0])
    recorded = [_on_circle(math.pi / 2 + 0.1), _on_circle(math.pi / 2 - 0.1)]
    est = estimate_contact(recorded, equilibrium, SPHERE, force_samples_n=[[0.0, 4.0, 0.0]])
    assert np.allclose(est.force_normal, [0.0, -1.0, 0.0])


def test_bad_input_raises_domain_errors():
    with pytest.raises(ContactEstimateError):
        estimate_contact([], CENTER, SPHERE)
    with pytest.raises(ContactEstimateError):
        estimate_contact([[0.0, math.nan, 0.0]], CENTER, SPHERE)
    with pytest.raises(ContactEstimateError):  # equilibrium right above the contact
        estimate_contact([CENTER], CENTER + np.array([0, 0, 0.1]), SPHERE)
    with pytest.raises(ContactEstimateError):
        horizontal_unit([0.0, 0.0, 1.0])
