"""Contact events from the endpoint force (ROS-free).

An arm is "in contact" once the force magnitude reaches `on_threshold_n`, and leaves contact
when it falls below `off_threshold_n` (< on: hysteresis, so noise around one threshold does
not chatter). An event is emitted on each entry into contact, at most one per
`min_interval_s` per arm (an entry sooner than that after the previous event is recorded as
contact but not reported).

Geometry. The sensed force `f` is the force the object applies to the end-effector (see
force_estimator), so it pushes the end-effector away from the object: the contact normal
points from the object into the end-effector, n = f / |f|, and the contact point on the
sphere's surface is p = c - r n, with c the end-effector (sphere) centre and r its radius
(0.04 m). All vectors in the frame of `f` and `c` (base_link).

Re-arming. A compliant arm pushed back by a contact can come to rest a few mm off its
equilibrium, held there by its joints' static friction: its sensed force then stays above
`off_threshold_n` after the contact is over, the arm stays "in contact" and the next contact
raises no event. `rearm(arm, baseline_force_n)` ends the contact and measures forces from the
baseline (the force sensed at rest) until the force falls below `off_threshold_n` by itself
(the arm back near its equilibrium; the baseline is dropped then). A change toward zero
force (the arm relaxing toward its equilibrium) is no contact. An event's force, normal and
point are those of the change from the baseline.

Sliding. With a `SlidingContactConfig` whose window is on, the normal of an end-effector
that slid along the surface before the event is the part of the force perpendicular to the
slide (friction tilts the force; see sliding_contact); the point follows that normal.

Units. Nothing here depends on the input being a force: any vector a contact pushes along its
normal works, with the thresholds in its unit (the compliance node feeds a compliant arm's
horizontal deflection [m] with thresholds in metres).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubot5_force.sliding_contact import SlidingContactConfig, SlidingNormal

END_EFFECTOR_RADIUS_M = 0.04


class ContactDetectorError(ValueError):
    """Bad detector settings or input."""


@dataclass(frozen=True)
class ContactEvent:
    """A contact sensed at one end-effector (mirrors ubot5_interfaces/ContactEvent)."""

    arm: str
    stamp_s: float
    contact_point_m: np.ndarray  # (3,) on the end-effector surface
    contact_normal: np.ndarray  # (3,) unit, from the object into the end-effector
    force_n: np.ndarray  # (3,)
    force_magnitude_n: float
    source: str = "force"
    sliding_angle_rad: float = 0.0  # the normal's turn from force / |force| for a slide


class ContactDetector:
    """Threshold-with-hysteresis contact detection, one state per arm."""

    def __init__(self, on_threshold_n: float = 3.0, off_threshold_n: float = 1.5,
                 min_interval_s: float = 0.5, radius_m: float = END_EFFECTOR_RADIUS_M,
                 arms=("left", "right"), sliding: SlidingContactConfig | None = None):
        values = (on_threshold_n, off_threshold_n, min_interval_s, radius_m)
        if not all(math.isfinite(v) for v in values):
            raise ContactDetectorError("contact detector settings must be finite")
        if on_threshold_n <= 0 or off_threshold_n < 0 or off_threshold_n > on_threshold_n:
            raise ContactDetectorError(
                "need on_threshold_n > 0 and 0 <= off_threshold_n <= on_threshold_n")
        if min_interval_s < 0 or radius_m < 0:
            raise ContactDetectorError("min_interval_s and radius_m must be >= 0")
        self.on_threshold_n = float(on_threshold_n)
        self.off_threshold_n = float(off_threshold_n)
        self.min_interval_s = float(min_interval_s)
        self.radius_m = float(radius_m)
        self._in_contact = {arm: False for arm in arms}
        self._last_event_s = {arm: -math.inf for arm in arms}
        self._baseline_n = {arm: np.zeros(3) for arm in arms}
        self.sliding = sliding or SlidingContactConfig()
        self._slides = {arm: SlidingNormal(self.sliding) for arm in arms}

    def in_contact(self, arm: str) -> bool:
        return self._in_contact[arm]

    def reset(self, arm: str | None = None) -> None:
        for a in ([arm] if arm else list(self._in_contact)):
            self._in_contact[a] = False
            self._last_event_s[a] = -math.inf
            self._baseline_n[a] = np.zeros(3)
            self._slides[a].clear()

    def rearm(self, arm: str, baseline_force_n) -> None:
        """End `arm`'s contact and measure its forces from `baseline_force_n` [N] (3,) (the
        force sensed at rest, no object touching) until the force falls below
        `off_threshold_n`."""
        if arm not in self._in_contact:
            raise ContactDetectorError(f"unknown arm '{arm}'")
        b = np.asarray(baseline_force_n, dtype=float)
        if b.shape != (3,) or not np.isfinite(b).all():
            raise ContactDetectorError("baseline force must be a finite 3-vector")
        self._in_contact[arm] = False
        self._baseline_n[arm] = b.copy()

    def update(self, arm: str, stamp_s: float, force_n, end_effector_centre_m
               ) -> ContactEvent | None:
        """Feed one force sample [N] and the end-effector centre [m]; an event or None."""
        if arm not in self._in_contact:
            raise ContactDetectorError(f"unknown arm '{arm}'")
        f = np.asarray(force_n, dtype=float)
        c = np.asarray(end_effector_centre_m, dtype=float)
        if f.shape != (3,) or c.shape != (3,):
            raise ContactDetectorError("force and centre must be 3-vectors")
        if not (np.isfinite(f).all() and np.isfinite(c).all() and math.isfinite(stamp_s)):
            raise ContactDetectorError("non-finite force, centre or stamp")
        self._slides[arm].add(float(stamp_s), c)
        if math.sqrt(float(f @ f)) < self.off_threshold_n:
            self._baseline_n[arm] = np.zeros(3)  # back near the equilibrium
        f = f - self._baseline_n[arm]  # the change a contact makes
        mag = math.sqrt(float(f @ f))
        if self._in_contact[arm]:
            if mag < self.off_threshold_n:
                self._in_contact[arm] = False
            return None
        if mag < self.on_threshold_n or float((f + self._baseline_n[arm]) @ f) <= 0.0:
            return None
        self._in_contact[arm] = True
        if stamp_s - self._last_event_s[arm] < self.min_interval_s:
            return None
        self._last_event_s[arm] = stamp_s
        normal, turned = self._slides[arm].normal(f)
        return ContactEvent(arm=arm, stamp_s=float(stamp_s),
                            contact_point_m=c - self.radius_m * normal, contact_normal=normal,
                            force_n=f.copy(), force_magnitude_n=mag, sliding_angle_rad=turned)
