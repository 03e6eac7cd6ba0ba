"""Sensitivity maps (Figure 4.4): IK round trip, reachability, values, images, speed."""

import math

import numpy as np
import pytest
from ubot5_force.arm_kinematics import forward_kinematics, jacobian, load_arm, within_limits
from ubot5_force.ellipsoids import FORCE, VELOCITY, plane_cut
from ubot5_force.sensitivity_map import compute_map, to_image, write_map_pngs, write_png


@pytest.fixture(scope="module")
def right_map():
    return compute_map(load_arm("right"), size=120)


@pytest.mark.parametrize("side,pan,twist", [("right", 0.0, 0.0), ("left", 0.0, 0.0),
                                            ("right", 0.0, 0.1)])
def test_map_ik_round_trip(side, pan, twist):
    geom = load_arm(side)
    m = compute_map(geom, size=80, pan=pan, twist=twist)
    q = m.configurations()[m.reachable]
    assert len(q) > 1000
    assert within_limits(geom, q).all()
    ee = forward_kinematics(geom, q) - geom.shoulder
    dx, dz = np.meshgrid(m.x, m.z)
    assert np.abs(ee[:, 0] - dx[m.reachable]).max() < 1e-9
    assert np.abs(ee[:, 2] - dz[m.reachable]).max() < 1e-9
    if pan == twist == 0:
        assert np.abs(ee[:, 1]).max() < 1e-12  # the sagittal plane through the shoulder
    assert np.allclose(m.end_effector[m.reachable] - geom.shoulder, ee, atol=1e-12)
    assert np.isnan(m.tilt[~m.reachable]).all() and np.isnan(m.force_major[~m.reachable]).all()


def test_reachable_pixels_are_exactly_those_the_arm_can_reach(right_map):
    """Against a dense forward-kinematics cloud over the (tilt, elbow) limits."""
    geom = load_arm("right")
    m = right_map
    tilt, elbow = np.meshgrid(np.linspace(geom.lower[0], geom.upper[0], 900),
                              np.linspace(geom.lower[3], geom.upper[3], 600))
    q = np.stack((tilt.ravel(), 0 * tilt.ravel(), 0 * tilt.ravel(), elbow.ravel()), axis=-1)
    cloud = forward_kinematics(geom, q) - geom.shoulder
    step = m.x[1] - m.x[0]
    col = np.floor((cloud[:, 0] - (m.x[0] - step / 2)) / step).astype(int)
    row = np.floor((cloud[:, 2] - (m.z[0] - step / 2)) / step).astype(int)
    hit = np.zeros_like(m.reachable)
    inside = (col >= 0) & (col < len(m.x)) & (row >= 0) & (row < len(m.z))
    hit[row[inside], col[inside]] = True
    # A pixel's centre is reachable iff the arm covers the pixel (away from the boundary).
    interior = hit & np.roll(hit, 1, 0) & np.roll(hit, -1, 0) & np.roll(hit, 1, 1) \
        & np.roll(hit, -1, 1)
    assert m.reachable[interior].all()
    assert not m.reachable[~hit].any()
    dx, dz = np.meshgrid(m.x, m.z)
    assert not m.reachable[np.hypot(dx, dz) > geom.reach].any()
    assert not m.reachable[np.hypot(dx, dz) < geom.upper_arm_length - geom.forearm_length].any()
    assert 0.3 < m.reachable.mean() < 0.7  # the tilt limits cut out the region behind, above


def test_map_values_are_the_plane_cut_major_axes(right_map):
    geom, m = load_arm("right"), right_map
    rows, cols = np.nonzero(m.reachable)
    pick = np.random.default_rng(0).choice(len(rows), 50, replace=False)
    q = m.configurations()[rows[pick], cols[pick]]
    jac = jacobian(geom, q)
    assert np.allclose(m.force_major[rows[pick], cols[pick]], plane_cut(FORCE, jac).major)
    assert np.allclose(m.velocity_major[rows[pick], cols[pick]], plane_cut(VELOCITY, jac).major)
    tilted = compute_map(geom, size=30, normal=(1.0, 0.0, 1.0))
    r, c = np.nonzero(tilted.reachable)
    q = tilted.configurations()[r, c]
    assert np.allclose(tilted.force_major[r, c], plane_cut(FORCE, jacobian(geom, q),
                                                           (1.0, 0.0, 1.0)).major)


def test_map_shows_the_thesis_pattern(right_map):
    """Force: darker (smaller) above and below the shoulder than in front; velocity: grows
    with the distance from the shoulder."""
    m = right_map

    def at(values, x, z):
        return values[np.argmin(np.abs(m.z - z)), np.argmin(np.abs(m.x - x))]

    below, front = at(m.force_major, 0.0, -0.36), at(m.force_major, 0.36, 0.0)
    above = at(m.force_major, 0.05, 0.36)
    assert below < front / 3 and above < front / 3
    assert at(m.velocity_major, 0.0, -0.08) < at(m.velocity_major, 0.0, -0.2) \
        < at(m.velocity_major, 0.0, -0.38)


def test_images_black_where_unreachable_and_saturated(right_map, tmp_path):
    m = right_map
    image = to_image(m.force_major, m.reachable, saturation_percentile=90)
    assert image.dtype == np.uint8 and image.shape == m.reachable.shape
    flipped = image[::-1]  # top row of the image is the highest z
    assert (flipped[~m.reachable] == 0).all()
    assert (flipped[m.reachable] > 0).all()
    limit = np.percentile(m.force_major[m.reachable & np.isfinite(m.force_major)], 90)
    assert (flipped[m.reachable & (m.force_major >= limit)] == 255).all()
    assert (flipped[m.reachable & (m.force_major < 0.9 * limit)] < 255).all()
    force_png, velocity_png = write_map_pngs(m, tmp_path)
    from matplotlib import image as mpimg

    read = mpimg.imread(force_png)
    assert read.shape[:2] == m.reachable.shape
    default = to_image(m.force_major, m.reachable)  # what write_map_pngs writes
    assert np.allclose(read[..., 0] * 255, default, atol=1)
    assert velocity_png.exists() and write_png(tmp_path / "x.png", image).stat().st_size > 100


def test_200_by_200_map():  # its time: scripts/experiment conditioning (map_seconds)
    m = compute_map(load_arm("right"), size=200)
    assert m.force_major.shape == (200, 200)


def test_bad_maps_are_refused():
    with pytest.raises(ValueError):
        compute_map(load_arm("right"), size=1)
    with pytest.raises(ValueError, match="not unique"):
        compute_map(load_arm("right"), size=10, pan=math.pi / 2)
