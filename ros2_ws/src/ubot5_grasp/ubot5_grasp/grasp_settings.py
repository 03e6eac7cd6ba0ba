"""Settings of the grasp-by-probing state machine (the `grasp` node's parameters), ROS-free.

Distances [m], speeds [m/s], forces [N], times [s], angles [rad]. Base frame (REP 103).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

NORMAL_SOURCES = ("chord", "displacement", "force")


class GraspSettingsError(ValueError):
    """A setting outside its valid range."""


@dataclass(frozen=True)
class GraspSettings:
    # Where to search when the goal gives no object centre: centre of the object at the grasp
    # plane [m] (base frame), and the half-width of the first probe's start (|y| from it).
    default_center_m: tuple = (0.26, 0.0, 0.44)
    approach_half_width_m: float = 0.25
    # Grasp plane = object centre z + this fraction of the object height (above the centre of
    # mass, so the held object hangs below the contact line).
    grasp_height_fraction: float = 0.15
    # Probing (6.2.2).
    probe_speed_m_s: float = 0.04
    touch_deflection_m: float = 0.012  # an arm waits here until the other arm touches too
    probe_deflection_m: float = 0.02  # the thesis's 2 cm
    max_probe_travel_m: float = 0.22  # no contact within this travel: "no contact found"
    approach_clearance_m: float = 0.03  # later probes start this far outside the surface
    settle_s: float = 0.3
    push_force_n: float = 5.0  # the thesis used 7 N
    push_ramp_s: float = 0.5  # up and down: about a second per push
    push_hold_s: float = 0.0
    push_settle_s: float = 0.4
    push_count: int = 3  # positions recorded after the last two
    # Which normal the grasp controller uses: "chord" (perpendicular to the chord through the
    # recorded positions; the thesis's when they are closer than min_chord_m),
    # "displacement" (the thesis's), "force" (from the sensed endpoint force).
    normal_source: str = "chord"
    min_chord_m: float = 0.01
    sphere_radius_m: float = 0.04
    # Grasp controller (6.1).
    residual_threshold: float = 0.006
    max_probes: int = 8
    step_gain: float = 1.6  # d eps = -step_gain * eps
    max_step_rad: float = math.radians(25.0)
    retract_speed_m_s: float = 0.08
    retract_tolerance_m: float = 0.015
    # Squeeze, lift, hold.
    squeeze_force_n: float = 16.0
    squeeze_speed_m_s: float = 0.04
    max_squeeze_travel_m: float = 0.15
    lift_height_m: float = 0.07
    lift_speed_m_s: float = 0.03
    max_extra_lift_m: float = 0.06  # equilibria may rise this much above lift_height_m
    hold_s: float = 5.0
    # Lost: an arm's squeeze compression falls below this fraction of its value after the
    # squeeze.
    lost_compression_fraction: float = 0.35
    release_clearance_m: float = 0.04
    # Per-phase time limits [s].
    move_timeout_s: float = 8.0
    mode_timeout_s: float = 2.0
    approach_timeout_s: float = 15.0
    push_timeout_s: float = 4.0
    lift_timeout_s: float = 10.0

    def __post_init__(self):
        positive = ("approach_half_width_m", "probe_speed_m_s", "touch_deflection_m",
                    "probe_deflection_m", "max_probe_travel_m", "push_ramp_s",
                    "residual_threshold", "step_gain", "max_step_rad", "retract_speed_m_s",
                    "retract_tolerance_m", "squeeze_force_n", "squeeze_speed_m_s",
                    "max_squeeze_travel_m", "lift_height_m", "lift_speed_m_s",
                    "release_clearance_m", "move_timeout_s", "mode_timeout_s",
                    "approach_timeout_s", "push_timeout_s", "lift_timeout_s")
        non_negative = ("min_chord_m", "approach_clearance_m", "settle_s", "push_force_n", "push_hold_s",
                        "push_settle_s", "sphere_radius_m", "max_extra_lift_m", "hold_s",
                        "grasp_height_fraction")
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in positive + non_negative:
                if not (isinstance(value, (int, float)) and math.isfinite(value)):
                    raise GraspSettingsError(f"{f.name} must be a finite number, got {value!r}")
                if f.name in positive and value <= 0:
                    raise GraspSettingsError(f"{f.name} must be > 0, got {value}")
                if value < 0:
                    raise GraspSettingsError(f"{f.name} must be >= 0, got {value}")
        if len(self.default_center_m) != 3 or not all(math.isfinite(v)
                                                      for v in self.default_center_m):
            raise GraspSettingsError("default_center_m needs 3 finite values")
        if self.touch_deflection_m > self.probe_deflection_m:
            raise GraspSettingsError("touch_deflection_m must not exceed probe_deflection_m")
        if self.push_count < 2:
            raise GraspSettingsError("push_count must be >= 2 (positions after the last two)")
        if self.max_probes < 1:
            raise GraspSettingsError("max_probes must be >= 1")
        if self.residual_threshold >= 1.0:
            raise GraspSettingsError("residual_threshold must be < 1")
        if self.normal_source not in NORMAL_SOURCES:
            raise GraspSettingsError(f"normal_source must be one of {NORMAL_SOURCES}")
        if not 0 < self.lost_compression_fraction < 1:
            raise GraspSettingsError("lost_compression_fraction must be in (0, 1)")
