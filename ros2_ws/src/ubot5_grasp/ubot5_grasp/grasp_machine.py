"""Bimanual grasp by probing (thesis chapter 6) as a state machine driven by sensed quantities.

ROS-free. A driver (the `grasp` node over DDS, or an in-process loop around the compliance
controller core) calls `step(t_s, sense)` at its control rate with what each arm's compliance
controller reports (mode in effect, measured end-effector and equilibrium positions, spring
force, force-profile state, and optionally the sensed endpoint force) and carries out the
returned per-arm orders (mode switches, equilibrium and endpoint targets, tangential pushes).
The machine never sees the object: only the arms.

Phases
------
move_to_start  endpoint mode, both end-effectors to their probe starts (the first probe:
               either side of the object centre at the grasp plane)
enter_compliant compliant mode (virtual springs)
approach       both equilibria move along the probe directions at `probe_speed_m_s`; an arm
               whose deflection along its direction passes `touch_deflection_m` waits for the
               other (so one arm does not shove the object alone), then both go on until
               `probe_deflection_m` (6.2.2: 2 cm)
push           `push_count` tangential pushes (ramped up and down), alternating direction;
               both arms push at once and their tangents are opposite, so the net force on
               the object cancels; positions recorded after the last two. A push that did
               not make an end-effector slide is repeated harder, and up to
               `max_extra_pushes` more are made while the last two positions lie closer than
               `min_chord_m`. `push_reversal` sets the push directions: "direct"
               perpendicular to each arm's present deflection; "tangent" along the tangent
               of the object as estimated (circle fitted to the last contacts, else the
               goal's centre); "relax" as tangent, and before each reversing push the
               equilibria move along it to where the end-effectors rest, measured, so the
               push ramps up from zero tangential spring pull; "balance" perpendicular to
               the line between the end-effectors (equal, antiparallel), after both
               equilibria shifted together so that the springs' sensed forces on the object
               sum to zero. `push_preload_m` > 0: before the first push the equilibria
               back off along the probe directions until the springs press only that far
               into the surface (a smaller normal force while pushing)
(estimate)     contact = mean of the recorded positions, inward normal = from it to the
               equilibrium; theta_1 (left), theta_2 (right), epsilon: a Table 6.1 row
retract        equilibria back toward the probe starts (compliant)
               ... then the pseudo-inverse step in (theta_1, theta_2), new starts on the circle
               fitted to the contacts, probing again along the last inward normals
squeeze        converged (epsilon < threshold): the equilibria move toward each other until
               each spring pushes with the squeeze force
lift           the equilibria rise until the end-effectors have risen `lift_height_m`
hold           `hold_s`, watching for a lost object (the squeeze compression collapses)
holding        success reported; the object stays held until `release()` or a new goal
set_down       (cancel / release / failure after lifting) equilibria back down
release        equilibria out of the object by `release_clearance_m`; arms left compliant
done           the outcome is reported once

Outcome reasons: "" (success), "no contact found", "object lost", "limits reached",
"cancelled", "preempted"; `message` says more.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from ubot5_grasp.contact_estimate import (
    ContactEstimate,
    ContactEstimateError,
    estimate_contact,
    horizontal_unit,
)
from ubot5_grasp.grasp_settings import GraspSettings
from ubot5_grasp.wrench_residual import (
    epsilon,
    fit_contact_circle,
    residual_step_rad,
)

ARMS = ("left", "right")
Z_AXIS = np.array([0.0, 0.0, 1.0])
MOVE_TOLERANCE_M = 0.006
MOVE_ACCEPT_M = 0.02  # after the move time-out, a start this close still does
PUSH_SLIDE_MIN_M = 0.004  # a push that moved the end-effector less than this ...
PUSH_GROWTH = 1.3  # ... is repeated this much harder (up to push_force_max_n)
STALL_WINDOW_S = 0.25  # a probing end-effector is blocked when, over this window, it ...
STALL_FRACTION = 0.3  # ... moved less than this fraction of the probe's travel
LOST_DEBOUNCE_S = 0.1
RELAX_TOLERANCE_M = 0.001  # a relaxed equilibrium is this close to its target
BALANCE_SHIFT_MAX_M = 0.02  # push_reversal "balance": the equilibria shift at most this far

REASON_NO_CONTACT = "no contact found"
REASON_LOST = "object lost"
REASON_LIMITS = "limits reached"
REASON_CANCELLED = "cancelled"
REASON_PREEMPTED = "preempted"

PROBING_PHASES = ("move_to_start", "enter_compliant", "approach", "push", "retract")
ACTIVE_PHASES = PROBING_PHASES + ("squeeze", "lift", "hold", "set_down", "release")


class GraspError(RuntimeError):
    """A request the machine cannot take now (a goal while busy, a bad goal, bad input)."""


@dataclass
class ArmSense:
    """One arm as its compliance controller reports it (base frame, [m], [N])."""

    mode: str  # in effect: "hold", "compliant" or "endpoint"
    endpoint_m: np.ndarray  # measured end-effector (sphere centre)
    equilibrium_m: np.ndarray  # virtual-spring equilibrium
    spring_force_n: np.ndarray = field(default_factory=lambda: np.zeros(3))
    profile_active: bool = False
    inputs_fresh: bool = True
    force_n: np.ndarray | None = None  # sensed endpoint force of the environment on the arm


@dataclass(frozen=True)
class Push:
    """A tangential push for `apply_force_profile`: direction (unit), [N], [s]."""

    direction: np.ndarray
    magnitude_n: float
    ramp_s: float
    hold_s: float


@dataclass
class ArmOrder:
    """What one arm's compliance controller should do now (None: nothing new)."""

    mode: str | None = None
    equilibrium_target_m: np.ndarray | None = None
    endpoint_target_m: np.ndarray | None = None
    push: Push | None = None
    cancel_push: bool = False
    tare: bool = False  # the arm rests free of contact: tare the endpoint-force estimate now


@dataclass(frozen=True)
class GraspGoal:
    """A grasp request; zeros take the settings' defaults."""

    object_center_m: np.ndarray | None = None  # approximate object centre [m], base frame
    object_height_m: float = 0.0
    residual_threshold: float = 0.0
    max_probes: int = 0
    squeeze_force_n: float = 0.0
    lift_height_m: float = 0.0


@dataclass(frozen=True)
class ProbeRecord:
    """One probe: a row of Table 6.1 and what it was computed from."""

    probe: int
    t_s: float
    theta_deg: tuple[float, float]  # left (theta_1), right (theta_2), in [0, 360)
    epsilon: float
    contacts: tuple[ContactEstimate, ContactEstimate]  # left, right
    equilibria_m: tuple[np.ndarray, np.ndarray]
    center_xy_m: np.ndarray  # circle fitted to the contacts
    radius_m: float  # of the end-effector centres' circle
    force_epsilon: float | None  # epsilon from the force normals (None: no force data)


@dataclass(frozen=True)
class GraspOutcome:
    success: bool
    reason: str
    message: str
    epsilon: float
    probes_used: int
    contact_points_m: tuple  # (left, right) or ()
    contact_normals: tuple  # inward, (left, right) or ()
    lifted_height_m: float


@dataclass
class StepOutput:
    orders: dict[str, ArmOrder]
    record: ProbeRecord | None = None  # a probe finished this step
    phase_changed: bool = False
    outcome: GraspOutcome | None = None  # the grasp finished this step


@dataclass
class _Glide:
    """A point moving from `start` to `end` at `speed` from time `t0` (streamed targets)."""

    start: np.ndarray
    end: np.ndarray
    speed: float
    t0: float

    def point(self, t: float) -> np.ndarray:
        delta = self.end - self.start
        length = float(np.linalg.norm(delta))
        if length < 1e-12:
            return self.end.copy()
        s = min(1.0, max(0.0, self.speed * (t - self.t0) / length))
        return self.start + s * delta

    def done(self, t: float) -> bool:
        length = float(np.linalg.norm(self.end - self.start))
        return self.speed * (t - self.t0) >= length


@dataclass
class _ProbeArm:
    start_m: np.ndarray  # end-effector start of this probe
    direction: np.ndarray  # unit, horizontal
    origin_m: np.ndarray | None = None  # equilibrium when the approach began
    travel_m: float = 0.0
    touched: bool = False
    done: bool = False
    recorded: list = field(default_factory=list)
    forces: list = field(default_factory=list)
    push_n: float = 0.0  # this arm's push magnitude now [N]
    tangent: np.ndarray | None = None  # push axis of this probe (push_reversal "relax")
    settled_m: np.ndarray | None = None  # where the last push left the end-effector
    settled: list = field(default_factory=list)  # positions after each push
    push_forces: list = field(default_factory=list)  # (push index, sensed force)
    history: deque = field(default_factory=deque)  # (t [s], end-effector along direction [m])

    def stalled(self, t_s: float, position_m: np.ndarray, window_s: float,
                max_progress_m: float) -> bool:
        """Whether the end-effector has moved less than `max_progress_m` along the probe
        direction over the last `window_s` (it is blocked, not lagging behind)."""
        self.history.append((t_s, float(position_m @ self.direction)))
        while len(self.history) > 1 and self.history[1][0] <= t_s - window_s:
            self.history.popleft()
        t0, s0 = self.history[0]
        return t_s - t0 >= 0.8 * window_s and self.history[-1][1] - s0 < max_progress_m


def _deg360(theta_rad: float) -> float:
    return math.degrees(theta_rad) % 360.0


class GraspMachine:
    """The grasp controller of both arms. `step()` at the control rate (50-500 Hz)."""

    def __init__(self, settings: GraspSettings | None = None):
        self.settings = settings or GraspSettings()
        self._phase = "idle"
        self._outcome: GraspOutcome | None = None
        self.records: list[ProbeRecord] = []
        self._out: StepOutput | None = None
        self._sense: dict[str, ArmSense] = {}
        self._entry_pending = False
        self._request: str | None = None
        self._request_message: str | None = None
        self._reset_goal_state()

    # -- public ------------------------------------------------------------------------------
    @property
    def phase(self) -> str:
        return self._phase

    @property
    def busy(self) -> bool:
        return self._phase in ACTIVE_PHASES

    @property
    def holding(self) -> bool:
        return self._phase == "holding"

    @property
    def waiting_to_squeeze(self) -> bool:
        """In the squeeze phase, the hands still holding for `squeeze_delay_s`."""
        return self._phase == "squeeze" and not self._squeeze_dir

    @property
    def outcome(self) -> GraspOutcome | None:
        return self._outcome

    @property
    def probes_used(self) -> int:
        return len(self.records)

    def start(self, goal: GraspGoal, t_s: float) -> None:
        """Begin a grasp. Raises GraspError while busy or when holding an object."""
        if self.busy:
            raise GraspError(f"a grasp is running (phase {self._phase})")
        if self.holding:
            raise GraspError("an object is held: release it first")
        s = self.settings
        center = goal.object_center_m
        if center is None:
            center = np.asarray(s.default_center_m, dtype=float)
            height = 0.0
        else:
            center = np.asarray(center, dtype=float)
            height = float(goal.object_height_m)
        if center.shape != (3,) or not np.isfinite(center).all():
            raise GraspError("object centre must be 3 finite values [m]")
        values = (height, goal.residual_threshold, goal.squeeze_force_n, goal.lift_height_m)
        if not all(math.isfinite(v) and v >= 0 for v in values) or goal.max_probes < 0:
            raise GraspError("goal values must be finite and >= 0")
        if goal.residual_threshold >= 1.0:
            raise GraspError("residual threshold must be < 1")
        self._reset_goal_state()
        self._threshold = goal.residual_threshold or s.residual_threshold
        self._max_probes = goal.max_probes or s.max_probes
        self._squeeze_force = goal.squeeze_force_n or s.squeeze_force_n
        self._lift_height = goal.lift_height_m or s.lift_height_m
        self._grasp_z = float(center[2] + s.grasp_height_fraction * height)
        self._center_xy = center[:2].copy()
        self._axis_xy = center[:2].copy()  # the object's axis as estimated [m]
        self.records = []
        self._outcome = None
        self._request = None
        w = s.approach_half_width_m
        self._probe = {
            "left": _ProbeArm(np.array([center[0], center[1] + w, self._grasp_z]),
                              np.array([0.0, -1.0, 0.0])),
            "right": _ProbeArm(np.array([center[0], center[1] - w, self._grasp_z]),
                               np.array([0.0, 1.0, 0.0])),
        }
        self._travel_limit = s.max_probe_travel_m
        self._enter("move_to_start", t_s)

    def cancel(self, reason: str = REASON_CANCELLED, message: str | None = None) -> bool:
        """Stop at the next step: set the object down if lifted, relax the squeeze, leave the
        arms compliant. The outcome (failure, `reason`, `message`) comes once the arms are
        clear. Drivers also abort this way when an order fails (reason "limits reached").
        False when there is nothing to cancel (idle, done, or already winding down)."""
        if not self.busy or self._pending is not None or self._request is not None:
            return False
        self._request = reason
        self._request_message = message
        return True

    def release(self) -> bool:
        """Set a held object down and let go (from the next step); False when none is held."""
        if not self.holding or self._request is not None:
            return False
        self._request = "release"
        return True

    def step(self, t_s: float, sense: dict[str, ArmSense]) -> StepOutput:
        """Advance the machine with the arms' present state; returns this step's orders."""
        for arm in ARMS:
            if arm not in sense:
                raise GraspError(f"no sensed state for the {arm} arm")
            a = sense[arm]
            for name in ("endpoint_m", "equilibrium_m", "spring_force_n"):
                v = np.asarray(getattr(a, name), dtype=float)
                if v.shape != (3,) or not np.isfinite(v).all():
                    raise GraspError(f"{arm} arm: {name} must be 3 finite values")
        self._out = StepOutput(orders={arm: ArmOrder() for arm in ARMS})
        self._sense = sense
        before = self._phase
        if self._entry_pending:
            self._entry_pending = False
            self._out.phase_changed = True
            self._run_entry(self._phase, t_s)
        request, self._request = self._request, None
        if request == "release" and self.holding:
            self._finish_after_release(t_s, True, "", "released")
        elif request is not None and self.busy and self._pending is None:
            message = self._request_message or f"{request} in phase {self._phase}"
            self._finish_after_release(t_s, False, request, message)
        else:
            handler = getattr(self, f"_run_{self._phase}", None)
            if handler is not None:
                handler(t_s, sense)
        self._out.phase_changed = self._phase != before or self._out.phase_changed
        out, self._out = self._out, None
        return out

    # -- bookkeeping -------------------------------------------------------------------------
    def _reset_goal_state(self) -> None:
        self._pending: GraspOutcome | None = None
        self._phase_start = 0.0
        self._probe: dict[str, _ProbeArm] = {}
        self._glides: dict[str, _Glide] = {}
        self._squeeze_dir: dict[str, np.ndarray] = {}
        self._squeeze_begin_s = 0.0
        self._compression0: dict[str, float] = {}
        self._lift_z0 = None
        self._lift_eq_rise = 0.0
        self._lifted_height = 0.0
        self._lost_since = None
        self._push_index = 0
        self._push_start = 0.0
        self._relax: dict | None = None  # equilibrium targets while relaxing before a push
        self._relax_start = 0.0
        self._relaxed_at: float | None = None
        self._after_glide = None  # what follows the glide before a push
        self._settle_start = None
        self._mode_wanted: str | None = None
        self._last_estimates: tuple | None = None
        self._travel_limit = 0.0

    def _enter(self, phase: str, t_s: float) -> None:
        """Switch phase; its entry (which gives orders) runs now inside `step`, else at the
        start of the next step."""
        self._phase = phase
        self._phase_start = t_s
        self._settle_start = None
        if self._out is None:
            self._entry_pending = True
            return
        self._out.phase_changed = True
        self._run_entry(phase, t_s)

    def _run_entry(self, phase: str, t_s: float) -> None:
        entry = getattr(self, f"_enter_{phase}", None)
        if entry is not None:
            entry(t_s)

    def _elapsed(self, t_s: float) -> float:
        return t_s - self._phase_start

    def _order(self, arm: str) -> ArmOrder:
        return self._out.orders[arm]

    def _set_mode(self, mode: str) -> None:
        self._mode_wanted = mode
        for arm in ARMS:
            self._order(arm).mode = mode

    def _modes_ready(self, t_s: float, sense) -> bool:
        """True once both arms run the wanted mode; fails the grasp on timeout."""
        if all(sense[a].mode == self._mode_wanted for a in ARMS):
            return True
        if self._elapsed(t_s) > self.settings.mode_timeout_s:
            self._fail(t_s, REASON_LIMITS, f"the compliance controller did not enter "
                       f"{self._mode_wanted} mode within {self.settings.mode_timeout_s:g} s")
        return False

    def _contacts_summary(self) -> tuple[tuple, tuple, float]:
        if not self.records:
            return (), (), math.nan
        last = self.records[-1]
        points = tuple(c.contact_point_m.copy() for c in last.contacts)
        normals = tuple(c.normal.copy() for c in last.contacts)
        return points, normals, last.epsilon

    def _make_outcome(self, success: bool, reason: str, message: str) -> GraspOutcome:
        points, normals, eps = self._contacts_summary()
        return GraspOutcome(success=success, reason=reason, message=message, epsilon=eps,
                            probes_used=len(self.records), contact_points_m=points,
                            contact_normals=normals, lifted_height_m=self._lifted_height)

    def _fail(self, t_s: float, reason: str, message: str) -> None:
        self._finish_after_release(t_s, False, reason, message)

    def _finish_after_release(self, t_s: float, success: bool, reason: str,
                              message: str) -> None:
        self._pending = self._make_outcome(success, reason, message)
        for arm in ARMS:
            self._order_cancel_push(arm)
        if self._lift_z0 is not None and self._lift_eq_rise > 0:
            self._enter("set_down", t_s)
        else:
            self._enter("release", t_s)

    def _order_cancel_push(self, arm: str) -> None:
        self._out.orders[arm].cancel_push = True

    def _finish(self, outcome: GraspOutcome, t_s: float, phase: str = "done") -> None:
        self._outcome = outcome
        self._out.outcome = outcome
        self._enter(phase, t_s)

    def _stream(self, t_s: float) -> bool:
        """Send the glides' present points as equilibrium targets; True when all are done."""
        for arm, glide in self._glides.items():
            self._order(arm).equilibrium_target_m = glide.point(t_s)
        return all(g.done(t_s) for g in self._glides.values())

    # -- probing -----------------------------------------------------------------------------
    def _enter_move_to_start(self, t_s: float) -> None:
        self._set_mode("endpoint")
        for arm in ARMS:
            self._order(arm).endpoint_target_m = self._probe[arm].start_m.copy()

    def _run_move_to_start(self, t_s: float, sense) -> None:
        if not self._modes_ready(t_s, sense):
            return
        for arm in ARMS:  # repeated: a driver that missed the first order catches up
            self._order(arm).endpoint_target_m = self._probe[arm].start_m.copy()
        errors = [float(np.linalg.norm(sense[a].endpoint_m - self._probe[a].start_m))
                  for a in ARMS]
        if max(errors) <= MOVE_TOLERANCE_M:  # there: let the arms come to rest
            if self._settle_start is None:
                self._settle_start = t_s
            if t_s - self._settle_start >= self.settings.settle_s:
                self._enter("enter_compliant", t_s)
        elif self._elapsed(t_s) > self.settings.move_timeout_s:
            if max(errors) <= MOVE_ACCEPT_M:  # friction holds it a little off: close enough
                self._enter("enter_compliant", t_s)
            else:
                self._fail(t_s, REASON_LIMITS, "probe start not reached within "
                           f"{self.settings.move_timeout_s:g} s (off by {max(errors):.3f} m)")

    def _enter_enter_compliant(self, t_s: float) -> None:
        for arm in ARMS:
            self._order(arm).tare = True
            # The equilibrium starts where the arm is; without a target of its own it would
            # head for the last one (the previous probe's retreat).
            self._order(arm).equilibrium_target_m = self._probe[arm].start_m.copy()
        self._set_mode("compliant")

    def _run_enter_compliant(self, t_s: float, sense) -> None:
        if not self._modes_ready(t_s, sense):
            return
        if self._settle_start is None:
            self._settle_start = t_s
        if t_s - self._settle_start >= self.settings.settle_s:
            self._enter("approach", t_s)

    def _enter_approach(self, t_s: float) -> None:
        for arm in ARMS:
            p = self._probe[arm]
            p.origin_m = np.asarray(self._sense[arm].equilibrium_m, dtype=float).copy()
            p.travel_m, p.touched, p.done = 0.0, False, False
            p.recorded, p.forces = [], []
        self._last_t = t_s

    def _probe_deflection(self, arm: str, sense) -> float:
        """How far the equilibrium is ahead of the end-effector along the probe [m]."""
        a = sense[arm]
        return float((a.equilibrium_m - a.endpoint_m) @ self._probe[arm].direction)

    def _run_approach(self, t_s: float, sense) -> None:
        s = self.settings
        dt = max(0.0, t_s - self._last_t)
        self._last_t = t_s
        # While a controller holds an arm (stale inputs) the probe waits.
        running = all(sense[a].mode == "compliant" and sense[a].inputs_fresh for a in ARMS)
        both_touched = all(self._probe[a].touched for a in ARMS)
        window = STALL_WINDOW_S
        for arm in ARMS:
            p = self._probe[arm]
            if not running:
                p.history.clear()
                continue
            deflection = self._probe_deflection(arm, sense)
            # A contact: the deflection passes the threshold and the end-effector has stopped
            # (friction makes a free arm lag its moving equilibrium by several mm too).
            stalled = p.stalled(t_s, sense[arm].endpoint_m, window,
                                STALL_FRACTION * s.probe_speed_m_s * window)
            if not p.touched and deflection >= s.touch_deflection_m and stalled:
                p.touched = True
            if p.touched and deflection >= s.probe_deflection_m and stalled:
                p.done = True
            waiting = p.touched and not both_touched
            if not p.done and not waiting:
                p.travel_m += s.probe_speed_m_s * dt
        for arm in ARMS:
            p = self._probe[arm]
            self._order(arm).equilibrium_target_m = p.origin_m + p.travel_m * p.direction
        gap = float(np.linalg.norm(sense["left"].endpoint_m - sense["right"].endpoint_m))
        untouched = [a for a in ARMS if not self._probe[a].touched]
        if untouched and gap < 2 * s.sphere_radius_m + 0.02:
            self._fail(t_s, REASON_NO_CONTACT, "the end-effectors met with nothing between")
            return
        for arm in untouched:
            if self._probe[arm].travel_m > self._travel_limit:
                self._fail(t_s, REASON_NO_CONTACT, f"{arm} arm: no contact within "
                           f"{self._travel_limit:.2f} m of probing")
                return
        if all(self._probe[a].done for a in ARMS):
            if self._settle_start is None:
                self._settle_start = t_s
            if t_s - self._settle_start >= s.settle_s:
                self._enter("push", t_s)
        elif self._elapsed(t_s) > s.approach_timeout_s:
            self._fail(t_s, REASON_LIMITS, "probe deflection not reached within "
                       f"{s.approach_timeout_s:g} s")

    def _enter_push(self, t_s: float) -> None:
        self._push_index = 0
        for arm in ARMS:
            p = self._probe[arm]
            p.push_n = self.settings.push_force_n
            p.settled_m = self._sense[arm].endpoint_m.copy()
            p.settled = []
        targets = self._unloaded_equilibria()
        if targets is None:
            self._start_push(t_s)
        else:  # the pushes start once the equilibria have backed off to the push preload
            self._glide_equilibria_to(targets, t_s, then=self._start_push)

    def _unloaded_equilibria(self) -> dict | None:
        """`push_preload_m` > 0: equilibria backed off along each probe direction so that the
        spring presses only that far into the surface during the pushes (a smaller normal
        force: less friction drag on the object and a smaller couple of the two opposite
        pushes) [m]; None when no arm presses deeper than that."""
        preload = self.settings.push_preload_m
        if preload <= 0:
            return None
        targets, backed = {}, False
        for arm in ARMS:
            eq = np.asarray(self._sense[arm].equilibrium_m, dtype=float)
            back = self._probe_deflection(arm, self._sense) - preload
            targets[arm] = eq - max(0.0, back) * self._probe[arm].direction
            backed = backed or back > 0
        return targets if backed else None

    def _deflection_tangent(self, arm: str) -> np.ndarray:
        a = self._sense[arm]
        try:
            normal = horizontal_unit(a.equilibrium_m - a.endpoint_m, "deflection")
        except ContactEstimateError:
            normal = self._probe[arm].direction
        return np.cross(Z_AXIS, normal)

    def _surface_tangent(self, arm: str) -> np.ndarray:
        """Tangent at the end-effector of the object as the robot knows it: perpendicular to
        the line from the estimated object axis (the circle fitted to the last contacts, else
        the goal's centre) to the end-effector; pointing the way z x (inward normal) does."""
        a = self._sense[arm]
        center = np.array([self._axis_xy[0], self._axis_xy[1], a.endpoint_m[2]])
        try:
            inward = horizontal_unit(center - a.endpoint_m, "axis - end-effector")
        except ContactEstimateError:
            return self._deflection_tangent(arm)
        return np.cross(Z_AXIS, inward)

    def _start_push(self, t_s: float) -> None:
        reversal = self.settings.push_reversal
        if reversal in ("relax", "tangent"):
            for arm in ARMS:
                self._probe[arm].tangent = self._surface_tangent(arm)
            if reversal == "relax" and self._push_index > 0:
                self._begin_relax(t_s)
                return
        if reversal == "balance":
            self._begin_balance(t_s)
            return
        self._issue_push(t_s)

    def _begin_balance(self, t_s: float) -> None:
        """push_reversal "balance": pushes perpendicular to the line between the
        end-effectors (antiparallel, equal: the two pushes cancel on the object), and before
        each push both equilibria shift by the same vector so that the two springs' forces,
        as sensed, sum to zero on the object (an object that the pushes' couple turns on its
        support slides under any net force)."""
        left, right = self._sense["left"], self._sense["right"]
        try:
            across = horizontal_unit(right.endpoint_m - left.endpoint_m, "left -> right")
        except ContactEstimateError:
            across = None
        for arm, inward in (("left", across), ("right", None if across is None else -across)):
            self._probe[arm].tangent = (self._deflection_tangent(arm) if inward is None
                                        else np.cross(Z_AXIS, inward))
        shift = self._balancing_shift(left, right)
        self._glide_equilibria_to({arm: self._sense[arm].equilibrium_m + shift for arm in ARMS},
                                  t_s)

    @staticmethod
    def _balancing_shift(left: ArmSense, right: ArmSense) -> np.ndarray:
        """The common shift of both equilibria that makes the springs' sensed forces on the
        object sum to zero (horizontal, at most BALANCE_SHIFT_MAX_M; stiffness from each
        spring's sensed force over its deflection) [m]."""
        stiffness = 0.0
        for a in (left, right):
            deflection = float(np.linalg.norm(a.equilibrium_m - a.endpoint_m))
            if deflection < 1e-4:
                return np.zeros(3)
            stiffness += float(np.linalg.norm(a.spring_force_n)) / deflection
        net = left.spring_force_n + right.spring_force_n
        shift = -np.array([net[0], net[1], 0.0]) / stiffness
        norm = float(np.linalg.norm(shift))
        if norm > BALANCE_SHIFT_MAX_M:
            shift *= BALANCE_SHIFT_MAX_M / norm
        return shift

    def _issue_push(self, t_s: float) -> None:
        s = self.settings
        sign = 1.0 if self._push_index % 2 == 0 else -1.0
        for arm in ARMS:
            p = self._probe[arm]
            tangent = p.tangent if p.tangent is not None else self._deflection_tangent(arm)
            magnitude = p.push_n
            if s.push_reversal == "balance":  # equal and opposite pushes
                magnitude = max(self._probe[a].push_n for a in ARMS)
            self._order(arm).push = Push(sign * tangent, magnitude, s.push_ramp_s,
                                         s.push_hold_s)
        self._push_start = t_s

    def _begin_relax(self, t_s: float) -> None:
        """Move each equilibrium along its push axis to the end-effector's measured rest: the
        tangential spring pull goes to zero, the pressing (normal) part stays."""
        targets = {}
        for arm in ARMS:
            a, t = self._sense[arm], self._probe[arm].tangent
            targets[arm] = a.equilibrium_m + float((a.endpoint_m - a.equilibrium_m) @ t) * t
        self._glide_equilibria_to(targets, t_s)

    def _glide_equilibria_to(self, targets: dict, t_s: float, then=None) -> None:
        """Before a push: both equilibria glide to `targets` [m] (`_run_relax` then waits
        for them and calls `then(t_s)`, by default issuing the push)."""
        self._relax = targets
        self._after_glide = then or self._issue_push
        for arm in ARMS:
            self._glides[arm] = _Glide(self._sense[arm].equilibrium_m.copy(), targets[arm],
                                       self.settings.probe_speed_m_s, t_s)
        self._relax_start = t_s
        self._relaxed_at = None

    def _run_relax(self, t_s: float, sense) -> None:
        s = self.settings
        glides_done = self._stream(t_s)
        there = all(float(np.linalg.norm(sense[a].equilibrium_m - self._relax[a]))
                    <= RELAX_TOLERANCE_M for a in ARMS)
        if glides_done and there:
            if self._relaxed_at is None:
                self._relaxed_at = t_s
            if t_s - self._relaxed_at >= s.push_settle_s:
                then, self._after_glide = self._after_glide, None
                self._relax = None
                self._glides = {}
                then(t_s)
        elif t_s - self._relax_start > s.push_timeout_s:
            self._fail(t_s, REASON_LIMITS, "the equilibria did not relax before a push")

    def _run_push(self, t_s: float, sense) -> None:
        s = self.settings
        if self._relax is not None:
            self._run_relax(t_s, sense)
            return
        profile_end = self._push_start + 2 * s.push_ramp_s + s.push_hold_s
        busy = any(sense[a].profile_active for a in ARMS)
        if t_s > profile_end + s.push_timeout_s:
            self._fail(t_s, REASON_LIMITS, "tangential push did not finish")
            return
        if busy or t_s < profile_end:
            return
        settle_end = profile_end + s.push_settle_s
        if t_s >= settle_end - min(0.2, s.push_settle_s):
            for arm in ARMS:  # the force normal: the last 0.2 s of each rest
                if sense[arm].force_n is not None:
                    self._probe[arm].push_forces.append(
                        (self._push_index, np.asarray(sense[arm].force_n, float)))
        if t_s < settle_end:
            return
        for arm in ARMS:
            p = self._probe[arm]
            x = sense[arm].endpoint_m.copy()
            # A push that did not make the end-effector slide is repeated harder.
            if float(np.linalg.norm(x - p.settled_m)) < PUSH_SLIDE_MIN_M:
                p.push_n = min(s.push_force_max_n, p.push_n * PUSH_GROWTH)
            p.settled_m = x
            p.settled.append(x)
        self._push_index += 1
        short = any(float(np.linalg.norm(self._probe[a].settled[-1] - self._probe[a].settled[-2]))
                    < s.min_chord_m for a in ARMS) if self._push_index >= 2 else True
        extra = self._push_index < s.push_count + s.max_extra_pushes
        if self._push_index < s.push_count or (short and extra):
            self._start_push(t_s)
            return
        first = self._push_index - 2  # positions after the last two pushes
        for arm in ARMS:
            p = self._probe[arm]
            p.recorded = p.settled[-2:]
            p.forces = [f for k, f in p.push_forces if k >= first]
        self._estimate(t_s, sense)

    def _estimate(self, t_s: float, sense) -> None:
        s = self.settings
        estimates = []
        try:
            for arm in ARMS:
                p = self._probe[arm]
                estimates.append(estimate_contact(
                    p.recorded, sense[arm].equilibrium_m, s.sphere_radius_m, p.forces or None,
                    min_chord_m=s.min_chord_m, use_chord=s.normal_source == "chord"))
        except ContactEstimateError as exc:
            self._fail(t_s, REASON_LIMITS, f"contact estimate failed: {exc}")
            return
        normals = [self._grasp_normal(e) for e in estimates]
        thetas = [math.atan2(-n[1], -n[0]) for n in normals]
        eps = epsilon(*thetas)
        force_eps = None
        if all(e.force_normal is not None for e in estimates):
            force_eps = epsilon(*(math.atan2(-e.force_normal[1], -e.force_normal[0])
                                  for e in estimates))
        fit = fit_contact_circle([e.end_effector_m for e in estimates], normals)
        record = ProbeRecord(
            probe=len(self.records) + 1, t_s=t_s,
            theta_deg=(_deg360(thetas[0]), _deg360(thetas[1])), epsilon=eps,
            contacts=(estimates[0], estimates[1]),
            equilibria_m=tuple(sense[a].equilibrium_m.copy() for a in ARMS),
            center_xy_m=fit.center_xy_m, radius_m=fit.radius_m, force_epsilon=force_eps)
        self.records.append(record)
        self._out.record = record
        self._last_estimates = (estimates, normals, thetas, fit)
        self._axis_xy = fit.center_xy_m.copy()
        if eps < self._threshold:
            self._enter("squeeze", t_s)
        elif len(self.records) >= self._max_probes:
            self._fail(t_s, REASON_LIMITS, f"{len(self.records)} probes without epsilon < "
                       f"{self._threshold:g} (last {eps:.3f})")
        else:
            self._enter("retract", t_s)

    def _grasp_normal(self, estimate: ContactEstimate) -> np.ndarray:
        if self.settings.normal_source == "force" and estimate.force_normal is not None:
            return estimate.force_normal
        return estimate.normal

    def _enter_retract(self, t_s: float) -> None:
        for arm in ARMS:
            a = self._sense[arm]
            self._glides[arm] = _Glide(a.equilibrium_m.copy(), self._probe[arm].start_m.copy(),
                                       self.settings.retract_speed_m_s, t_s)

    def _run_retract(self, t_s: float, sense) -> None:
        s = self.settings
        glides_done = self._stream(t_s)
        close = all(float(np.linalg.norm(sense[a].endpoint_m - self._probe[a].start_m))
                    <= s.retract_tolerance_m for a in ARMS)
        if close or (glides_done and self._elapsed(t_s) > s.move_timeout_s):
            self._glides = {}
            problem = self._plan_next_probe()
            if problem:
                self._fail(t_s, REASON_LIMITS, problem)
            else:
                self._enter("move_to_start", t_s)

    def _plan_next_probe(self) -> str:
        """New starts: the pseudo-inverse step in (theta_1, theta_2) on the fitted circle,
        probing along the last inward normals so that the equilibrium ends on the new ray.
        Returns what is wrong when the step makes no sense ("" when it does)."""
        s = self.settings
        estimates, normals, thetas, fit = self._last_estimates
        step = residual_step_rad(thetas[0], thetas[1], s.step_gain, s.max_step_rad)
        depth = s.probe_deflection_m
        planned = {}
        for k, arm in enumerate(ARMS):
            theta = thetas[k] + step[k]
            ray = np.array([math.cos(theta), math.sin(theta)])
            final_xy = fit.center_xy_m + (fit.radius_m - depth) * ray
            direction = normals[k]
            start_xy = final_xy - (depth + s.approach_clearance_m) * direction[:2]
            shift = float(np.linalg.norm(start_xy - estimates[k].end_effector_m[:2]))
            if shift > s.max_replan_shift_m:
                return (f"implausible contacts: the {arm} arm's next probe would start "
                        f"{shift:.2f} m from its last contact (circle radius "
                        f"{fit.radius_m:.2f} m)")
            planned[arm] = _ProbeArm(np.array([start_xy[0], start_xy[1], self._grasp_z]),
                                     direction.copy())
        self._probe.update(planned)
        self._travel_limit = min(s.max_probe_travel_m,
                                 2 * (s.approach_clearance_m + depth) + 0.05)
        return ""

    # -- squeeze, lift, hold -----------------------------------------------------------------
    def _enter_squeeze(self, t_s: float) -> None:
        self._squeeze_dir = {}
        self._squeeze_begin_s = t_s + self.settings.squeeze_delay_s
        if self.settings.squeeze_delay_s > 0.0:
            for arm in ARMS:  # hold where the last probe left them
                self._order(arm).equilibrium_target_m = self._sense[arm].equilibrium_m.copy()
        else:
            self._begin_squeeze(t_s)

    def _begin_squeeze(self, t_s: float) -> None:
        s = self.settings
        left, right = self._sense["left"].endpoint_m, self._sense["right"].endpoint_m
        inward = horizontal_unit(right - left, "left to right")
        self._squeeze_dir = {"left": inward, "right": -inward}
        for arm in ARMS:
            eq = self._sense[arm].equilibrium_m.copy()
            self._glides[arm] = _Glide(eq, eq + s.max_squeeze_travel_m * self._squeeze_dir[arm],
                                       s.squeeze_speed_m_s, t_s)
        self._squeeze_stop = {arm: None for arm in ARMS}

    def _squeeze_push_n(self, arm: str, sense) -> float:
        return float(sense[arm].spring_force_n @ self._squeeze_dir[arm])

    def _compression(self, arm: str, sense) -> float:
        a = sense[arm]
        return float((a.equilibrium_m - a.endpoint_m) @ self._squeeze_dir[arm])

    def _run_squeeze(self, t_s: float, sense) -> None:
        s = self.settings
        if not self._squeeze_dir:
            if t_s < self._squeeze_begin_s:
                return
            self._begin_squeeze(t_s)
        for arm in ARMS:
            if self._squeeze_stop[arm] is None:
                if self._squeeze_push_n(arm, sense) >= self._squeeze_force:
                    self._squeeze_stop[arm] = self._glides[arm].point(t_s)
                else:
                    self._order(arm).equilibrium_target_m = self._glides[arm].point(t_s)
            if self._squeeze_stop[arm] is not None:
                self._order(arm).equilibrium_target_m = self._squeeze_stop[arm]
        if all(v is not None for v in self._squeeze_stop.values()):
            if self._settle_start is None:
                self._settle_start = t_s
            if t_s - self._settle_start >= s.settle_s:
                self._glides = {}
                self._enter("lift", t_s)
        elif all(g.done(t_s) for g in self._glides.values()):
            self._fail(t_s, REASON_LIMITS, f"squeeze force {self._squeeze_force:g} N not "
                       f"reached within {s.max_squeeze_travel_m:g} m")

    def _enter_lift(self, t_s: float) -> None:
        s = self.settings
        self._compression0 = {a: self._compression(a, self._sense) for a in ARMS}
        self._lift_z0 = float(np.mean([self._sense[a].endpoint_m[2] for a in ARMS]))
        rise = self._lift_height + s.max_extra_lift_m
        speed = s.lift_takeup_speed_m_s or s.lift_speed_m_s
        self._taking_up = speed != s.lift_speed_m_s
        for arm in ARMS:
            eq = self._sense[arm].equilibrium_m.copy()
            self._glides[arm] = _Glide(eq, eq + rise * Z_AXIS, speed, t_s)
        self._lift_eq0 = {a: self._sense[a].equilibrium_m[2] for a in ARMS}

    def _rise(self, sense) -> float:
        return float(np.mean([sense[a].endpoint_m[2] for a in ARMS])) - self._lift_z0

    def _check_lost(self, t_s: float, sense) -> bool:
        frac = self.settings.lost_compression_fraction
        weak = [a for a in ARMS
                if self._compression(a, sense) < frac * max(self._compression0[a], 1e-3)]
        if not weak:
            self._lost_since = None
            return False
        if self._lost_since is None:
            self._lost_since = t_s
        if t_s - self._lost_since >= LOST_DEBOUNCE_S:
            self._fail(t_s, REASON_LOST, f"squeeze compression collapsed on the "
                       f"{' and '.join(weak)} arm during {self._phase}")
            return True
        return False

    def _run_lift(self, t_s: float, sense) -> None:
        s = self.settings
        self._lift_eq_rise = float(np.mean([sense[a].equilibrium_m[2] - self._lift_eq0[a]
                                            for a in ARMS]))
        self._lifted_height = max(0.0, self._rise(sense))
        if self._check_lost(t_s, sense):
            return
        if self._lifted_height >= self._lift_height:
            for arm in ARMS:
                self._order(arm).equilibrium_target_m = sense[arm].equilibrium_m.copy()
            self._glides = {}
            self._enter("hold", t_s)
            return
        if self._taking_up and self._lifted_height >= s.liftoff_rise_m:
            self._taking_up = False  # off its support: on at the lift speed
            self._glides = {arm: _Glide(g.point(t_s), g.end, s.lift_speed_m_s, t_s)
                            for arm, g in self._glides.items()}
        glides_done = self._stream(t_s)
        if (glides_done and self._elapsed(t_s) > 1.0) or self._elapsed(t_s) > s.lift_timeout_s:
            self._fail(t_s, REASON_LIMITS, f"lifted only {self._lifted_height:.3f} m of "
                       f"{self._lift_height:.3f} m")

    def _run_hold(self, t_s: float, sense) -> None:
        self._lifted_height = max(0.0, self._rise(sense))
        if self._check_lost(t_s, sense):
            return
        if self._elapsed(t_s) >= self.settings.hold_s:
            outcome = self._make_outcome(True, "", f"held {self._lifted_height:.3f} m up for "
                                         f"{self.settings.hold_s:g} s")
            self._finish(outcome, t_s, phase="holding")

    def _run_holding(self, t_s: float, sense) -> None:
        self._lifted_height = max(0.0, self._rise(sense))

    # -- set down and release ----------------------------------------------------------------
    def _enter_set_down(self, t_s: float) -> None:
        s = self.settings
        self._glides = {}
        for arm in ARMS:
            eq = self._sense[arm].equilibrium_m.copy()
            drop = max(0.0, eq[2] - self._lift_eq0[arm])
            self._glides[arm] = _Glide(eq, eq - drop * Z_AXIS, s.lift_speed_m_s, t_s)

    def _run_set_down(self, t_s: float, sense) -> None:
        done = self._stream(t_s)
        if done:
            if self._settle_start is None:
                self._settle_start = t_s
            if t_s - self._settle_start >= self.settings.settle_s:
                self._lift_eq_rise = 0.0
                self._enter("release", t_s)
        elif self._elapsed(t_s) > self.settings.lift_timeout_s:
            self._enter("release", t_s)

    def _enter_release(self, t_s: float) -> None:
        self._glides = {}
        for arm in ARMS:  # hold the equilibria where they are until the release moves them
            self._order(arm).equilibrium_target_m = self._sense[arm].equilibrium_m.copy()
        self._set_mode("compliant")
        self._release_ready = False

    def _run_release(self, t_s: float, sense) -> None:
        s = self.settings
        if not self._release_ready:
            if all(sense[a].mode == "compliant" for a in ARMS):
                self._release_ready = True
                for arm in ARMS:
                    a = sense[arm]
                    outward = self._outward(arm, sense)
                    target = a.endpoint_m + s.release_clearance_m * outward
                    self._glides[arm] = _Glide(a.equilibrium_m.copy(), target,
                                               s.retract_speed_m_s, t_s)
            elif self._elapsed(t_s) > s.mode_timeout_s:
                self._complete_release(t_s)
            return
        if self._stream(t_s) or self._elapsed(t_s) > s.move_timeout_s:
            self._complete_release(t_s)

    def _outward(self, arm: str, sense) -> np.ndarray:
        if arm in self._squeeze_dir:
            return -self._squeeze_dir[arm]
        if arm in self._probe:
            return -self._probe[arm].direction
        return np.zeros(3)

    def _complete_release(self, t_s: float) -> None:
        self._glides = {}
        outcome = self._pending or self._make_outcome(False, REASON_CANCELLED, "released")
        if outcome.success:  # a release of a held object: report what was held
            outcome = replace(outcome, message="released")
        self._pending = None
        self._finish(outcome, t_s)
