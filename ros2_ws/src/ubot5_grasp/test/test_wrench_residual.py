import math

import numpy as np
import pytest
from ubot5_grasp.wrench_residual import (
    ResidualError,
    contact_angle_rad,
    epsilon,
    epsilon_jacobian,
    fit_contact_circle,
    inward_normal,
    pseudo_inverse,
    residual,
    residual_step_rad,
    wrap_angle_rad,
)

RNG = np.random.default_rng(7)


def test_epsilon_is_the_squared_mean_wrench_of_unit_inward_forces():
    for _ in range(50):
        t1, t2 = RNG.uniform(-math.pi, math.pi, 2)
        w1, w2 = inward_normal(t1), inward_normal(t2)
        rho = (w1 + w2) / 2
        assert np.allclose(residual(t1, t2), rho)
        assert epsilon(t1, t2) == pytest.approx(float(rho @ rho), abs=1e-12)
        assert epsilon(t1, t2) == pytest.approx((1 + math.cos(t1 - t2)) / 2, abs=1e-12)


def test_epsilon_limits_and_the_thesis_table_rows():
    assert epsilon(0.0, math.pi) == pytest.approx(0.0, abs=1e-15)
    assert epsilon(0.3, 0.3) == pytest.approx(1.0)
    # Table 6.1 (angles printed to the degree): probes 1, 2 and 9 give 0.204, 0.286, 0.006.
    assert epsilon(math.radians(201), math.radians(327)) == pytest.approx(0.204, abs=0.005)
    assert epsilon(math.radians(212), math.radians(327)) == pytest.approx(0.286, abs=0.005)
    assert epsilon(math.radians(178), math.radians(350)) == pytest.approx(0.006, abs=0.002)


def test_jacobian_matches_finite_differences():
    h = 1e-6
    for _ in range(50):
        t1, t2 = RNG.uniform(-math.pi, math.pi, 2)
        fd = np.array([(epsilon(t1 + h, t2) - epsilon(t1 - h, t2)) / (2 * h),
                       (epsilon(t1, t2 + h) - epsilon(t1, t2 - h)) / (2 * h)])
        assert np.allclose(epsilon_jacobian(t1, t2), fd, atol=1e-8)


def test_pseudo_inverse_is_a_right_inverse_and_vanishes_with_the_jacobian():
    for _ in range(20):
        j = RNG.normal(size=2)
        assert float(j @ pseudo_inverse(j)) == pytest.approx(1.0)
    assert np.array_equal(pseudo_inverse(np.zeros(2)), np.zeros(2))
    with pytest.raises(ResidualError):
        pseudo_inverse([1.0, math.nan])


@pytest.mark.parametrize("gain", [0.5, 1.0, 1.6])
def test_the_step_reduces_epsilon(gain):
    for _ in range(200):
        t1 = RNG.uniform(-math.pi, math.pi)
        t2 = t1 + math.pi + RNG.uniform(-1.2, 1.2)  # up to ~70 deg from antipodal
        if epsilon(t1, t2) < 1e-9:
            continue
        step = residual_step_rad(t1, t2, gain=gain)
        assert epsilon(t1 + step[0], t2 + step[1]) < epsilon(t1, t2)
        assert step[0] == pytest.approx(-step[1])  # minimum norm: equal and opposite


def test_a_newton_step_halves_a_small_angle_error():
    phi = math.radians(10)
    t1, t2 = math.radians(90) + phi / 2, math.radians(-90) - phi / 2
    step = residual_step_rad(t1, t2, gain=1.0)
    new_error = abs(wrap_angle_rad((t1 + step[0]) - (t2 + step[1]) - math.pi))
    assert new_error == pytest.approx(phi / 2, rel=0.02)


def test_the_step_is_clipped_and_zero_at_the_optimum():
    step = residual_step_rad(0.0, 0.5, gain=1.0, max_step_rad=0.1)
    assert np.max(np.abs(step)) == pytest.approx(0.1)
    assert np.allclose(residual_step_rad(0.4, 0.4 + math.pi), 0.0, atol=1e-12)
    with pytest.raises(ResidualError):
        residual_step_rad(0.0, 1.0, gain=0.0)


def test_contact_angle_round_trips_through_the_inward_normal():
    for theta in np.linspace(-3.1, 3.1, 13):
        assert contact_angle_rad(inward_normal(theta)) == pytest.approx(theta)
    # Left arm on the +y side of an object pushes toward -y: theta = +90 deg.
    assert math.degrees(contact_angle_rad([0.0, -1.0, 0.0])) == pytest.approx(90.0)
    with pytest.raises(ResidualError):
        contact_angle_rad([0.0, 0.0, 1.0])


def test_circle_fit_recovers_centre_and_radius_from_exact_contacts():
    center, radius = np.array([0.27, -0.02]), 0.14
    for t1, t2 in [(1.9, -1.4), (2.4, -1.2), (1.57, -1.57)]:
        points = [np.r_[center + radius * np.array([math.cos(t), math.sin(t)]), 0.4]
                  for t in (t1, t2)]
        fit = fit_contact_circle(points, [inward_normal(t1), inward_normal(t2)])
        assert fit.from_normals
        assert np.allclose(fit.center_xy_m, center, atol=1e-9)
        assert fit.radius_m == pytest.approx(radius)


def test_circle_fit_falls_back_when_normals_point_apart():
    points = [np.array([0.2, 0.1, 0.0]), np.array([0.2, -0.1, 0.0])]
    fit = fit_contact_circle(points, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
    assert not fit.from_normals
    assert np.allclose(fit.center_xy_m, [0.2, 0.0])
    assert fit.radius_m == pytest.approx(0.1)
