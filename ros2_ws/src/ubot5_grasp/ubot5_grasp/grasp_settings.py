"""Settings of the grasp-by-probing state machine (the `grasp` node's parameters), ROS-free.

Distances [m], speeds [m/s], forces [N], times [s], angles [rad]. Base frame (REP 103).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

NORMAL_SOURCES = ("chord", "displacement", "force")
PUSH_REVERSALS = ("balance", "tangent", "relax", "direct")


class GraspSettingsError(ValueError):
    """A setting outside its valid range."""


@dataclass(frozen=True)
class GraspSettings:
    # Where to search when the goal gives no object centre: the object's axis at the grasp
    # plane [m] (base frame; the simulator's default bucket), and the half-width of the first
    # probe's start (|y| from it).
    default_center_m: tuple = (0.23, 0.0, 0.495)
    approach_half_width_m: float = 0.25
    # Grasp plane = object centre z + this fraction of the object height (above the centre of
    # mass, so the held object hangs below the contact line).
    grasp_height_fraction: float = 0.2
    # Probing (6.2.2).
    probe_speed_m_s: float = 0.04
    touch_deflection_m: float = 0.006  # an arm waits here until the other arm touches too
    probe_deflection_m: float = 0.012  # the thesis: 2 cm (with 7 N pushes)
    max_probe_travel_m: float = 0.22  # no contact within this travel: "no contact found"
    approach_clearance_m: float = 0.03  # later probes start this far outside the surface
    settle_s: float = 0.3
    push_force_n: float = 6.0  # the thesis: 7 N
    push_force_max_n: float = 7.5  # pushes that do not make the arm slide grow up to this
    max_extra_pushes: int = 1  # more pushes while the last two positions are too close
    push_ramp_s: float = 0.5  # up and down: about a second per push
    push_hold_s: float = 0.0
    push_settle_s: float = 0.3
    push_count: int = 3  # positions recorded after the last two
    # Inward deflection the springs hold into the surface during the pushes [m]: before the
    # first push the equilibria back off along the probe directions to it (a smaller pressing
    # force N: the friction drag 2 mu N and the couple 2 R mu N of the two opposite pushes
    # shrink, and so does the chord). 0: the probe's deflection as it ended.
    push_preload_m: float = 0.006
    # How the pushes of a probe are directed: "direct" (the thesis's: perpendicular to the
    # present deflection, at once against the pull the last push left), "tangent" (along the
    # tangent of the object as estimated: the circle fitted to the last contacts, else the
    # goal's centre), "relax" (as tangent, and before a reversing push the equilibrium
    # moves along it to where the end-effector rests: the push ramps up from zero
    # tangential pull), "balance" (perpendicular to the line between the end-effectors,
    # equal and opposite, after both equilibria shifted so the springs' sensed forces sum
    # to zero on the object).
    push_reversal: str = "direct"
    # Which normal the grasp controller uses: "chord" (perpendicular to the chord through the
    # recorded positions; the thesis's when they are closer than min_chord_m),
    # "displacement" (the thesis's), "force" (from the sensed endpoint force).
    normal_source: str = "chord"
    min_chord_m: float = 0.01
    sphere_radius_m: float = 0.04
    # Grasp controller (6.1).
    residual_threshold: float = 0.006
    max_probes: int = 8
    step_gain: float = 1.2  # d eps = -step_gain * eps
    max_step_rad: float = math.radians(25.0)
    retract_speed_m_s: float = 0.08
    retract_tolerance_m: float = 0.015
    # A step that would start the next probe farther than this from the last contact means
    # the contact estimates do not describe a convex object: "limits reached".
    max_replan_shift_m: float = 0.12
    # Squeeze, lift, hold. `squeeze_delay_s`: once the probes are good enough the hands hold
    # where they are this long before the squeeze begins (0: at once; a balancing robot
    # rolls back to where it stood meanwhile: its probing drift is what the lift's forward
    # roll adds to).
    squeeze_delay_s: float = 0.0
    squeeze_force_n: float = 18.0
    squeeze_speed_m_s: float = 0.06
    max_squeeze_travel_m: float = 0.15
    lift_height_m: float = 0.07
    lift_speed_m_s: float = 0.05
    # Until the hands have risen `liftoff_rise_m` (the object left its support) the equilibria
    # rise at this speed (0: lift_speed_m_s): a balancing robot takes the weight up slowly.
    lift_takeup_speed_m_s: float = 0.0
    liftoff_rise_m: float = 0.005
    max_extra_lift_m: float = 0.06  # equilibria may rise this much above lift_height_m
    hold_s: float = 5.0
    # Lost: an arm's squeeze compression falls below this fraction of its value after the
    # squeeze.
    lost_compression_fraction: float = 0.35
    release_clearance_m: float = 0.04
    # Per-phase time limits [s].
    move_timeout_s: float = 6.0
    mode_timeout_s: float = 5.0
    approach_timeout_s: float = 15.0
    push_timeout_s: float = 4.0
    lift_timeout_s: float = 10.0

    def __post_init__(self):
        positive = ("approach_half_width_m", "probe_speed_m_s", "touch_deflection_m",
                    "probe_deflection_m", "max_probe_travel_m", "push_ramp_s",
                    "residual_threshold", "step_gain", "max_step_rad", "retract_speed_m_s",
                    "retract_tolerance_m", "max_replan_shift_m", "squeeze_force_n",
                    "squeeze_speed_m_s", "max_squeeze_travel_m", "lift_height_m", "lift_speed_m_s",
                    "release_clearance_m", "move_timeout_s", "mode_timeout_s",
                    "approach_timeout_s", "push_timeout_s", "lift_timeout_s")
        non_negative = ("push_force_max_n", "min_chord_m", "approach_clearance_m", "settle_s",
                        "push_force_n", "push_hold_s", "push_settle_s", "sphere_radius_m",
                        "push_preload_m",
                        "max_extra_lift_m", "hold_s", "grasp_height_fraction",
                        "lift_takeup_speed_m_s", "liftoff_rise_m", "squeeze_delay_s")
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
        if self.max_extra_pushes < 0:
            raise GraspSettingsError("max_extra_pushes must be >= 0")
        if self.push_force_max_n < self.push_force_n:
            raise GraspSettingsError("push_force_max_n must be >= push_force_n")
        if self.push_preload_m > self.probe_deflection_m:
            raise GraspSettingsError("push_preload_m must not exceed probe_deflection_m")
        if self.push_count < 2:
            raise GraspSettingsError("push_count must be >= 2 (positions after the last two)")
        if self.max_probes < 1:
            raise GraspSettingsError("max_probes must be >= 1")
        if self.residual_threshold >= 1.0:
            raise GraspSettingsError("residual_threshold must be < 1")
        if self.push_reversal not in PUSH_REVERSALS:
            raise GraspSettingsError(f"push_reversal must be one of {PUSH_REVERSALS}")
        if self.normal_source not in NORMAL_SOURCES:
            raise GraspSettingsError(f"normal_source must be one of {NORMAL_SOURCES}")
        if not 0 < self.lost_compression_fraction < 1:
            raise GraspSettingsError("lost_compression_fraction must be in (0, 1)")


# The `grasp` node's parameter for each setting: (description, low, high) (None: no range).
DESCRIPTIONS = {
    "default_center_m": ("search here when a goal gives no object centre: the object's axis "
                         "at the grasp plane (x, y, z) [m], base frame", None, None),
    "approach_half_width_m": ("first probe starts this far either side of the centre [m]",
                              0.05, 0.5),
    "grasp_height_fraction": ("grasp plane = object centre z + this fraction of its height",
                              0.0, 0.5),
    "probe_speed_m_s": ("equilibrium speed along the probe path [m/s]", 0.005, 0.2),
    "touch_deflection_m": ("deflection at which an arm waits for the other to touch [m]",
                           0.001, 0.1),
    "probe_deflection_m": ("deflection that ends the probe motion (thesis: 2 cm) [m]",
                           0.002, 0.1),
    "max_probe_travel_m": ("no contact within this much probing: no contact found [m]",
                           0.01, 0.5),
    "approach_clearance_m": ("later probes start this far outside the surface [m]", 0.0, 0.2),
    "settle_s": ("rest time before probing, pushing and lifting [s]", 0.0, 5.0),
    "push_force_n": ("tangential push magnitude (thesis: 7 N) [N]", 0.0, 20.0),
    "push_force_max_n": ("pushes that do not make the end-effector slide grow up to this [N]",
                         0.0, 20.0),
    "max_extra_pushes": ("more pushes while the last two positions are closer than "
                         "min_chord_m", 0, 10),
    "push_ramp_s": ("tangential push ramp up, and down, time [s]", 0.05, 5.0),
    "push_hold_s": ("tangential push hold time at full force [s]", 0.0, 5.0),
    "push_settle_s": ("rest after each push before recording [s]", 0.0, 5.0),
    "push_count": ("tangential pushes per probe (positions recorded after the last two)",
                   2, 10),
    "push_preload_m": ("inward spring deflection held during the pushes: the equilibria back "
                       "off to it first (0: as probed) [m]", 0.0, 0.1),
    "push_reversal": ("push directions: direct (perpendicular to the deflection), tangent "
                      "(of the estimated object), relax (tangent, reversing pushes from zero "
                      "spring pull) or balance (antiparallel, springs' net force zeroed first)",
                      None, None),
    "normal_source": ("normal the grasp controller uses: chord, displacement (thesis) or force",
                      None, None),
    "min_chord_m": ("the chord normal needs the recorded positions this far apart [m]",
                    0.0, 0.1),
    "sphere_radius_m": ("end-effector sphere radius [m]", 0.0, 0.2),
    "residual_threshold": ("converged when epsilon falls below this (goal default)", 1e-6, 0.99),
    "max_probes": ("probes before giving up (goal default)", 1, 100),
    "step_gain": ("pseudo-inverse step: d epsilon = -step_gain * epsilon", 0.01, 10.0),
    "max_step_rad": ("largest contact-angle step per probe [rad]", 0.01, 1.5),
    "retract_speed_m_s": ("equilibrium speed backing off a probe and releasing [m/s]",
                          0.005, 0.5),
    "retract_tolerance_m": ("a retreat is done within this distance of the probe start [m]",
                            0.001, 0.1),
    "max_replan_shift_m": ("a next probe start farther than this from the last contact: "
                           "limits reached [m]", 0.01, 0.5),
    "squeeze_force_n": ("spring force each arm squeezes with (goal default) [N]", 0.5, 40.0),
    "squeeze_speed_m_s": ("equilibrium speed while squeezing [m/s]", 0.005, 0.5),
    "max_squeeze_travel_m": ("equilibria move at most this far to squeeze [m]", 0.01, 0.5),
    "lift_height_m": ("lift the end-effectors this much (goal default) [m]", 0.005, 0.3),
    "lift_speed_m_s": ("equilibrium speed while lifting and setting down [m/s]", 0.005, 0.5),
    "lift_takeup_speed_m_s": ("equilibrium speed while lifting until the hands rose "
                              "liftoff_rise_m (0: lift_speed_m_s) [m/s]", 0.0, 0.5),
    "liftoff_rise_m": ("hands risen this much: the object left its support [m]", 0.0, 0.1),
    "squeeze_delay_s": ("the hands hold where the last probe left them this long before the "
                        "squeeze [s]", 0.0, 30.0),
    "max_extra_lift_m": ("equilibria may rise this much beyond the lift height [m]", 0.0, 0.3),
    "hold_s": ("hold the object up this long before reporting success [s]", 0.0, 600.0),
    "lost_compression_fraction": ("object lost when an arm's squeeze deflection falls below "
                                  "this fraction of its value after squeezing", 0.01, 0.99),
    "release_clearance_m": ("let go by moving the equilibria this far out of the object [m]",
                            0.005, 0.3),
    "move_timeout_s": ("time limit of endpoint moves and retreats [s]", 0.5, 120.0),
    "mode_timeout_s": ("time limit for the controller to switch modes [s]", 0.1, 30.0),
    "approach_timeout_s": ("time limit of one probe's approach [s]", 0.5, 300.0),
    "push_timeout_s": ("a push must end this long after its profile [s]", 0.1, 60.0),
    "lift_timeout_s": ("time limit of lifting and setting down [s]", 0.5, 120.0),
}
