"""Sliding-contact normal: friction's tilt removed across the slide, kept otherwise."""

import math

import numpy as np
import pytest
from ubot5_force.contact_detector import ContactDetector
from ubot5_force.sliding_contact import SlidingContactConfig, SlidingContactError, SlidingNormal

WALL_NORMAL = np.array([-1.0, 0.0, 0.0])  # a wall ahead pushes the sphere back


def _slid(config, velocity_m_s, seconds=1.0, rate_hz=250.0, start=(0.3, 0.0, 0.4)):
    s = SlidingNormal(config)
    for k in range(int(seconds * rate_hz) + 1):
        s.add(k / rate_hz, np.asarray(start) + np.asarray(velocity_m_s) * k / rate_hz)
    return s


def _friction_force(normal, slide_direction, mu, normal_force_n=5.0):
    t = np.asarray(slide_direction, float) / np.linalg.norm(slide_direction)
    return normal_force_n * (np.asarray(normal, float) - mu * t)


@pytest.mark.parametrize("mu", [0.2, 0.5, 0.9, 1.1])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_sliding_along_a_wall_gives_the_wall_normal(mu, sign):
    slide = [0.0, sign * 0.039, 0.0]
    s = _slid(SlidingContactConfig(window_s=0.5), slide)
    force = _friction_force(WALL_NORMAL, slide, mu)
    plain = force / np.linalg.norm(force)
    assert math.degrees(math.acos(plain @ WALL_NORMAL)) == pytest.approx(
        math.degrees(math.atan(mu)))  # what force / |force| would say
    normal, turned = s.normal(force)
    np.testing.assert_allclose(normal, WALL_NORMAL, atol=1e-9)
    assert turned == pytest.approx(math.atan(mu))


def test_a_diagonal_wall():
    wall = np.array([-math.cos(0.6), math.sin(0.6), 0.0])
    tangent = np.array([math.sin(0.6), math.cos(0.6), 0.0])
    s = _slid(SlidingContactConfig(window_s=0.5), 0.03 * tangent)
    normal, _ = s.normal(_friction_force(wall, tangent, 0.5))
    np.testing.assert_allclose(normal, wall, atol=1e-9)


def test_driving_into_the_surface_keeps_the_force_direction():
    s = _slid(SlidingContactConfig(window_s=0.5), [0.05, 0.01, 0.0])  # mostly into the wall
    force = np.array([-5.0, 1.0, 0.0])
    normal, turned = s.normal(force)
    np.testing.assert_allclose(normal, force / np.linalg.norm(force))
    assert turned == 0.0


def test_at_rest_or_off_or_before_a_full_window_keeps_the_force_direction():
    force = np.array([-4.0, 2.0, 0.0])
    plain = force / np.linalg.norm(force)
    at_rest = _slid(SlidingContactConfig(window_s=0.5), [0.0, 0.002, 0.0])  # 1 mm < 5 mm
    off = _slid(SlidingContactConfig(window_s=0.0), [0.0, -0.04, 0.0])
    short = _slid(SlidingContactConfig(window_s=0.5), [0.0, -0.04, 0.0], seconds=0.2)
    for s in (at_rest, off, short):
        normal, turned = s.normal(force)
        np.testing.assert_allclose(normal, plain)
        assert turned == 0.0


def test_friction_never_pushes_the_way_it_slides():
    # the tangential part points along the slide: not friction, keep force / |force|
    s = _slid(SlidingContactConfig(window_s=0.5), [0.0, 0.039, 0.0])
    force = _friction_force(WALL_NORMAL, [0.0, -1.0, 0.0], 0.5)
    normal, turned = s.normal(force)
    np.testing.assert_allclose(normal, force / np.linalg.norm(force))
    assert turned == 0.0


def test_friction_angle_limit():
    slide = [0.0, 0.039, 0.0]
    s = _slid(SlidingContactConfig(window_s=0.5, max_friction_angle_rad=math.radians(30)), slide)
    force = _friction_force(WALL_NORMAL, slide, 1.0)  # 45 deg: beyond the limit
    normal, turned = s.normal(force)
    np.testing.assert_allclose(normal, force / np.linalg.norm(force))
    assert turned == 0.0


def test_the_clock_going_back_drops_the_history():
    s = _slid(SlidingContactConfig(window_s=0.5), [0.0, 0.039, 0.0])
    s.add(0.0, [0.3, 0.0, 0.4])
    assert s.slide_m() is None


def test_detector_event_uses_the_sliding_normal_and_point():
    det = ContactDetector(on_threshold_n=5.0, off_threshold_n=1.5, min_interval_s=0.3,
                          sliding=SlidingContactConfig(window_s=0.5))
    slide = np.array([0.0, -0.039, 0.0])
    centre0 = np.array([0.25, -0.15, 0.4])
    event = None
    for k in range(400):
        t = k / 250.0
        force = _friction_force(WALL_NORMAL, slide, 0.5, normal_force_n=0.02 * k)
        event = det.update("right", t, force, centre0 + slide * t) or event
        if event is not None:
            break
    assert event is not None
    np.testing.assert_allclose(event.contact_normal, WALL_NORMAL, atol=1e-9)
    np.testing.assert_allclose(event.contact_point_m,
                               centre0 + slide * event.stamp_s + [0.04, 0.0, 0.0], atol=1e-9)
    assert event.sliding_angle_rad == pytest.approx(math.atan(0.5))
    np.testing.assert_allclose(event.force_n, _friction_force(
        WALL_NORMAL, slide, 0.5, normal_force_n=0.02 * k))  # the force as sensed


def test_detector_without_sliding_is_unchanged():
    det = ContactDetector(on_threshold_n=5.0, off_threshold_n=1.5)
    slide = np.array([0.0, -0.039, 0.0])
    force = _friction_force(WALL_NORMAL, slide, 0.5)
    for k in range(200):
        event = det.update("left", k / 250.0, force * k / 100.0, [0.25, 0.15, 0.4] + slide * k)
        if event is not None:
            break
    np.testing.assert_allclose(event.contact_normal, force / np.linalg.norm(force))
    assert event.sliding_angle_rad == 0.0


@pytest.mark.parametrize("kwargs", [{"window_s": -0.1}, {"min_slide_m": 0.0},
                                    {"max_friction_angle_rad": 0.0},
                                    {"max_friction_angle_rad": math.pi / 2},
                                    {"window_s": math.nan}])
def test_bad_settings(kwargs):
    with pytest.raises(SlidingContactError):
        SlidingContactConfig(**kwargs)


def test_bad_input():
    s = SlidingNormal(SlidingContactConfig(window_s=0.5))
    with pytest.raises(SlidingContactError):
        s.add(0.0, [0.0, math.nan, 0.0])
    with pytest.raises(SlidingContactError):
        s.add(0.0, [0.0, 0.0])
    with pytest.raises(SlidingContactError):
        s.normal([0.0, 0.0, 0.0])


def test_detector_reset_forgets_the_slide():
    det = ContactDetector(on_threshold_n=5.0, off_threshold_n=1.5,
                          sliding=SlidingContactConfig(window_s=0.5))
    slide = np.array([0.0, -0.039, 0.0])
    for k in range(200):
        det.update("right", k / 250.0, [0.0, 0.0, 0.0], [0.25, -0.15, 0.4] + slide * k / 250.0)
    det.reset("right")
    force = _friction_force(WALL_NORMAL, slide, 0.5)
    event = det.update("right", 0.8, force, [0.25, -0.15, 0.4] + slide * 0.8)
    np.testing.assert_allclose(event.contact_normal, force / np.linalg.norm(force))
