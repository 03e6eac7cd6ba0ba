"""Contact detector: threshold, hysteresis, minimum interval, contact geometry."""

import numpy as np
import pytest
from ubot5_force.contact_detector import ContactDetector, ContactDetectorError

CENTRE = np.array([0.3, -0.2, 0.4])


def test_event_geometry():
    det = ContactDetector(on_threshold_n=3.0, off_threshold_n=1.0, min_interval_s=0.5)
    # an object below pushes the end-effector up: force +z, normal +z, contact at the bottom
    event = det.update("right", 1.0, [0.0, 0.0, 5.0], CENTRE)
    assert event is not None and event.arm == "right" and event.source == "force"
    np.testing.assert_allclose(event.contact_normal, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(event.contact_point_m, CENTRE - [0.0, 0.0, 0.04])
    assert event.force_magnitude_n == pytest.approx(5.0)
    np.testing.assert_allclose(np.linalg.norm(event.contact_normal), 1.0)


def test_hysteresis_and_min_interval():
    det = ContactDetector(on_threshold_n=3.0, off_threshold_n=1.0, min_interval_s=0.5)
    f = lambda mag: [mag, 0.0, 0.0]  # noqa: E731
    assert det.update("left", 0.00, f(2.9), CENTRE) is None
    assert det.update("left", 0.01, f(3.1), CENTRE) is not None
    assert det.in_contact("left")
    assert det.update("left", 0.02, f(2.0), CENTRE) is None  # still in contact (> off)
    assert det.update("left", 0.03, f(3.5), CENTRE) is None  # no re-trigger while in contact
    assert det.update("left", 0.04, f(0.5), CENTRE) is None  # released
    assert not det.in_contact("left")
    assert det.update("left", 0.10, f(4.0), CENTRE) is None  # too soon after the last event
    assert det.in_contact("left")
    det.update("left", 0.20, f(0.0), CENTRE)
    assert det.update("left", 0.70, f(4.0), CENTRE) is not None  # 0.69 s after: reported
    # arms are independent
    assert det.update("right", 0.70, f(4.0), CENTRE) is not None


def test_bad_settings_and_input():
    with pytest.raises(ContactDetectorError):
        ContactDetector(on_threshold_n=1.0, off_threshold_n=2.0)
    with pytest.raises(ContactDetectorError):
        ContactDetector(on_threshold_n=float("nan"))
    det = ContactDetector()
    with pytest.raises(ContactDetectorError):
        det.update("right", 0.0, [float("nan"), 0.0, 0.0], CENTRE)
    with pytest.raises(ContactDetectorError):
        det.update("middle", 0.0, [0.0, 0.0, 0.0], CENTRE)
    with pytest.raises(ContactDetectorError):
        det.update("right", 0.0, [0.0, 0.0], CENTRE)


def test_rearm_reports_the_next_contact_of_an_arm_resting_off_its_equilibrium():
    """An arm held 1.6 N off its equilibrium after a bump stays "in contact" (above the 1 N
    off threshold) and hides the next wall; re-armed from that rest force it reports the
    next wall, with the normal of the change the wall makes."""
    det = ContactDetector(on_threshold_n=2.0, off_threshold_n=1.0, min_interval_s=0.3)
    rest = np.array([1.6, 0.0, 0.0])  # pushed back by the last bump, held there by friction
    assert det.update("left", 0.0, [3.0, 0.0, 0.0], CENTRE) is not None  # the bump
    assert det.update("left", 1.0, rest, CENTRE) is None
    assert det.in_contact("left")
    # without re-arming, a wall at the side 2.5 N raises no event
    assert det.update("left", 2.0, rest + [0.0, -2.5, 0.0], CENTRE) is None
    det.update("left", 2.1, rest, CENTRE)
    det.rearm("left", rest)
    assert not det.in_contact("left")
    assert det.update("left", 3.0, rest + [0.0, -1.5, 0.0], CENTRE) is None  # < 2 N change
    event = det.update("left", 3.1, rest + [0.0, -2.5, 0.0], CENTRE)
    assert event is not None
    np.testing.assert_allclose(event.contact_normal, [0.0, -1.0, 0.0])
    assert event.force_magnitude_n == pytest.approx(2.5)


def test_rearmed_arm_relaxing_to_its_equilibrium_is_no_contact():
    det = ContactDetector(on_threshold_n=2.0, off_threshold_n=1.0, min_interval_s=0.0)
    rest = np.array([-3.0, 0.5, 0.0])
    det.rearm("right", rest)
    for k, scale in enumerate(np.linspace(1.0, 0.0, 11)):  # the arm creeps back
        assert det.update("right", 0.1 * k, scale * rest, CENTRE) is None
    # back near the equilibrium the baseline is dropped: forces count from zero again
    event = det.update("right", 2.0, [-2.2, 0.0, 0.0], CENTRE)
    assert event is not None and event.force_magnitude_n == pytest.approx(2.2)
    with pytest.raises(ContactDetectorError):
        det.rearm("right", [float("nan"), 0.0, 0.0])
    with pytest.raises(ContactDetectorError):
        det.rearm("middle", [0.0, 0.0, 0.0])
