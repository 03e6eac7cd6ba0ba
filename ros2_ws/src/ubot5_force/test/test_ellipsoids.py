"""Force and velocity ellipsoids and their plane cuts: closed-form cases and sampling."""

import math

import numpy as np
import pytest
from ubot5_force.arm_kinematics import jacobian, load_arm
from ubot5_force.ellipsoids import (
    FORCE,
    VELOCITY,
    ellipsoid,
    gram,
    plane_basis,
    plane_cut,
    sampled_major_axis,
    smallest_singular_value,
    sym3_eigvalsh,
)


def planar_two_link(l1, l2, q1, q2, plane="xy"):
    """3 x 2 Jacobian of a planar two-link arm moving in the base x-y or x-z plane."""
    a = -l1 * math.sin(q1) - l2 * math.sin(q1 + q2)
    b = -l2 * math.sin(q1 + q2)
    c = l1 * math.cos(q1) + l2 * math.cos(q1 + q2)
    d = l2 * math.cos(q1 + q2)
    rows = [[a, b], [c, d], [0.0, 0.0]] if plane == "xy" else [[a, b], [0.0, 0.0], [c, d]]
    return np.array(rows)


def two_link_eigenvalues(l1, l2, q2):
    """Eigenvalues of J J^T of a planar two-link arm: trace T and determinant D^2."""
    trace = l1**2 + 2 * l2**2 + 2 * l1 * l2 * math.cos(q2)
    det = (l1 * l2 * math.sin(q2)) ** 2
    root = math.sqrt(trace**2 - 4 * det)
    return (trace - root) / 2, (trace + root) / 2


def test_golden_ratio_two_link_arm():
    """l1 = l2 = 1, elbow at 90 deg: J J^T has eigenvalues phi^2 and 1/phi^2."""
    phi = (1 + math.sqrt(5)) / 2
    jac = planar_two_link(1.0, 1.0, 0.3, math.pi / 2)
    velocity = plane_cut(VELOCITY, jac)
    force = plane_cut(FORCE, jac)
    assert velocity.major == pytest.approx(phi, rel=1e-12)
    assert velocity.minor == pytest.approx(1 / phi, rel=1e-12)
    assert force.major == pytest.approx(phi, rel=1e-12)  # 1 / sqrt(1/phi^2)
    assert force.minor == pytest.approx(1 / phi, rel=1e-12)
    # The force ellipse's major axis is the velocity ellipse's minor axis (duality).
    assert abs(force.major_direction @ velocity.minor_direction) == pytest.approx(1, abs=1e-12)


@pytest.mark.parametrize("l1,l2,q1,q2", [(0.22, 0.18, 0.4, 1.1), (1.0, 0.5, -2.0, 2.5),
                                         (0.3, 0.3, 1.0, -0.7)])
def test_horizontal_two_link_arm_closed_form(l1, l2, q1, q2):
    jac = planar_two_link(l1, l2, q1, q2, "xy")
    small, big = two_link_eigenvalues(l1, l2, q2)
    velocity, force = plane_cut(VELOCITY, jac), plane_cut(FORCE, jac)
    assert velocity.major == pytest.approx(math.sqrt(big), rel=1e-10)
    assert velocity.minor == pytest.approx(math.sqrt(small), rel=1e-10)
    assert force.major == pytest.approx(1 / math.sqrt(small), rel=1e-10)
    assert force.minor == pytest.approx(1 / math.sqrt(big), rel=1e-10)
    # The major direction is the eigenvector: |J J^T u| = big |u|.
    g = gram(jac)
    assert np.linalg.norm(g @ velocity.major_direction) == pytest.approx(big, rel=1e-9)
    assert velocity.major_direction[2] == 0.0
    # 3-D ellipsoids: flat in z for velocity, unbounded in z for force.
    vel3, force3 = ellipsoid(jac, VELOCITY), ellipsoid(jac, FORCE)
    assert vel3.semi_axes == pytest.approx([math.sqrt(big), math.sqrt(small), 0.0], abs=1e-12)
    assert vel3.amplification == pytest.approx([big, small, 0.0], abs=1e-12)
    assert force3.semi_axes[0] == math.inf
    assert abs(force3.axes[2, 0]) == pytest.approx(1.0)
    assert force3.semi_axes[1:] == pytest.approx([1 / math.sqrt(small), 1 / math.sqrt(big)])


def test_vertical_two_link_arm_cut_by_the_horizontal_plane():
    """An arm moving in the x-z plane: the horizontal cut is a segment along x."""
    l1, l2, q1, q2 = 0.22, 0.18, -1.2, 0.9
    jac = planar_two_link(l1, l2, q1, q2, "xz")
    planar = jac[[0, 2]]
    velocity, force = plane_cut(VELOCITY, jac), plane_cut(FORCE, jac)
    # Largest v_x with v_z = 0 and |qdot| = 1: qdot = J^-1 (v_x, 0).
    assert velocity.major == pytest.approx(1 / np.linalg.norm(np.linalg.solve(planar, [1, 0])))
    assert velocity.minor == 0.0
    assert abs(velocity.major_direction[0]) == pytest.approx(1.0)
    # Largest f_x with |J^T f| = 1 is 1 / |row x of J|; a force along y needs no torque.
    assert force.minor == pytest.approx(1 / np.linalg.norm(planar[0]))
    assert force.major == math.inf
    assert abs(force.major_direction[1]) == pytest.approx(1.0)


def _arm_jacobians(n=300, seed=0):
    geom = load_arm("right")
    q = np.random.default_rng(seed).uniform(geom.lower, geom.upper, size=(n, 4))
    return jacobian(geom, q)


@pytest.mark.parametrize("normal", [None, (0.0, 0.0, 2.0), (1.0, 0.0, 0.0), (0.3, -0.5, 0.8)])
def test_plane_cut_matches_the_definition(normal):
    """Axes = 1 / sqrt(eig(P^T A^-1 P)) with explicit inverses (non-singular arms)."""
    jac = _arm_jacobians()
    g = gram(jac)
    basis, n = plane_basis(normal)
    assert np.allclose(basis.T @ basis, np.eye(2)) and np.allclose(basis.T @ n, 0)
    for kind, precision in ((FORCE, g), (VELOCITY, np.linalg.inv(g))):
        m = np.einsum("ia,nij,jb->nab", basis, precision, basis)
        expected = 1 / np.sqrt(np.linalg.eigvalsh(m))  # descending axes
        cut = plane_cut(kind, jac, normal)
        assert np.allclose(cut.major, expected[:, 0], rtol=1e-8)
        assert np.allclose(cut.minor, expected[:, 1], rtol=1e-8)
        # The major direction lies in the plane and on the ellipse boundary.
        d = cut.major_direction
        assert np.allclose(d @ n, 0, atol=1e-12)
        boundary = np.einsum("ni,nij,nj->n", d * cut.major[:, None], precision,
                             d * cut.major[:, None])
        assert np.allclose(boundary, 1.0, rtol=1e-8)


def test_cut_axes_are_invariant_under_rotations():
    jac = _arm_jacobians(50, seed=1)
    angle = 0.7
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]) @ np.array([[1, 0, 0], [0, c, -s],
                                                                     [0, s, c]])
    normal = np.array([0.2, 0.1, 1.0])
    for kind in (FORCE, VELOCITY):
        a = plane_cut(kind, jac, normal)
        b = plane_cut(kind, rot @ jac, rot @ normal)
        assert np.allclose(a.major, b.major, rtol=1e-9)
        assert np.allclose(a.minor, b.minor, rtol=1e-9)


@pytest.mark.parametrize("kind", [FORCE, VELOCITY])
@pytest.mark.parametrize("normal", [None, (0.4, 0.2, 1.0)])
def test_sampled_major_axis_converges_to_the_exact_one(kind, normal):
    """The thesis's ray-sampling estimate approaches the exact major axis from below.

    With n rays the nearest is at most pi / (2 n) from the major axis, so for an ellipse of
    eccentricity e = major / minor the relative error is at most (e^2 - 1) sin^2(pi/2n) / 2.
    """
    jac = _arm_jacobians(200, seed=2)
    cut = plane_cut(kind, jac, normal)
    exact, ecc = cut.major, cut.major / cut.minor
    previous = np.zeros_like(exact)
    worst, typical = [], []
    for k in range(2, 15):
        n = 2**k
        estimate, direction = sampled_major_axis(kind, jac, normal, n_directions=n)
        assert direction.shape == (200, 3)
        assert np.all(estimate <= exact * (1 + 1e-12))  # a ray never reaches past the ellipse
        assert np.all(estimate >= previous * (1 - 1e-12))  # nested direction sets
        previous = estimate
        error = (exact - estimate) / exact
        assert np.all(error <= (ecc**2 - 1) * math.sin(math.pi / (2 * n)) ** 2 / 2 + 1e-12)
        worst.append(float(error.max()))
        typical.append(float(np.median(error)))
    assert typical[0] > 1e-2  # 4 directions are a poor estimate ...
    assert typical[10] < 1e-6  # ... 4096 nearly exact
    assert worst[-1] < 1e-4 and worst[-1] < worst[6] / 100 < worst[0] / 100


def test_sampling_agrees_with_closed_form_two_link():
    jac = planar_two_link(0.22, 0.18, 0.4, 1.1)
    small, _ = two_link_eigenvalues(0.22, 0.18, 1.1)
    estimate, _ = sampled_major_axis(FORCE, jac, n_directions=20000)
    assert estimate == pytest.approx(1 / math.sqrt(small), rel=1e-7)


def test_force_and_velocity_ellipsoids_are_dual():
    jac = _arm_jacobians(100, seed=3)
    vel, force = ellipsoid(jac, VELOCITY), ellipsoid(jac, FORCE)
    assert np.allclose(vel.semi_axes * force.semi_axes[:, ::-1], 1.0, rtol=1e-8)
    assert np.allclose(force.amplification, force.semi_axes**2)
    assert np.all(np.diff(vel.semi_axes, axis=-1) <= 0)  # largest first
    for k in range(3):  # same principal directions, reversed order
        dots = np.abs(np.einsum("ni,ni->n", vel.axes[:, :, k], force.axes[:, :, 2 - k]))
        assert np.allclose(dots, 1.0, atol=1e-6)
    # The eigenvectors and amplifications reproduce J J^T.
    rebuilt = np.einsum("nik,nk,njk->nij", vel.axes, vel.amplification, vel.axes)
    assert np.allclose(rebuilt, gram(jac), atol=1e-14)


def test_closed_form_cubic_eigenvalues():
    jac = _arm_jacobians(1000, seed=4)
    g = gram(jac)
    assert np.allclose(sym3_eigvalsh(g), np.linalg.eigvalsh(g), atol=1e-11)
    assert np.allclose(sym3_eigvalsh(np.eye(3) * 2.0), 2.0)
    assert np.allclose(smallest_singular_value(jac), np.linalg.svd(jac)[1][:, -1], atol=1e-6)


def test_bad_kind_is_refused():
    with pytest.raises(ValueError):
        plane_cut("torque", np.eye(3))
    with pytest.raises(ValueError):
        ellipsoid(np.eye(3), "stiffness")
