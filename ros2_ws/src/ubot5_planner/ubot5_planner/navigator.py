"""The maze navigator (thesis 5.2), ROS-free: follows the planner's streamline by touch.

Drives along the steepest-descent direction of the harmonic function at `explore_speed_m_s`
where the way ahead is new (an unknown wall may be met any moment: the impact force grows
with the speed) and at `cruise_speed_m_s` where the way ahead (`driven_ahead_m` along the
heading) lies on the path it has driven (the body has been there), with a turn rate
proportional to the heading error; turns in place (zero speed, constant turn rate) when the
error exceeds `turn_in_place_rad` until it is below `resume_drive_rad`, keeping the
direction it began to turn in while the error is above `turn_commit_rad` (off by default; a
goal behind the robot is as far either way round: the sign of a heading error near 180 deg
flips with odometry noise, and following it reverses turns mid-way); the turn rate is capped
at `explore_turn_rate_rad_s` where the way is new (the end-effectors, 0.24 m from the
centre, sweep into unknown walls too), and there to a curve no tighter than
`explore_min_turn_radius_m` (off by default), and not toward a side whose sphere was pressed
from outside for `side_touch_clear_m` of travel (`side_touch_force_n`, off by default: a wall
end beside the arm, under the contact threshold; a sphere sliding along what it touches
counts only the force across its slide, `side_touch_slide_window_s`); ramps the speed
references linearly. On a bump (a contact event from a compliant end-effector) it stops
(braking at `bump_decel_m_s2`) and backs up by odometry along the path it drove forward
before the bump, less the stretches earlier back-ups reversed along (the rear steered onto
it, gain `backup_turn_gain_per_s`, at most `backup_max_turn_rate_rad_s`, turning in place where the
path driven turned in place; 0 reverses straight; a turn in place blocked before it has
reversed `backup_distance_m` reverses straight from there): nothing senses behind, and only
where the body has been is known to be clear. It reverses `backup_distance_m` and on until
the circle the robot sweeps turning in place (`turn_clearance_m` from its centre: the
end-effectors reach 0.28 m) is clear of every wall patch felt so far (at most
`max_backup_distance_m`; or until the path driven is used up; or until reversing gains less
than 1 cm in `backup_stall_s`: something behind), then inserts every contact sensed since
the bump into the planner, re-plans and goes on. Within `approach_distance_m` of a wall
patch felt before it drives at `approach_speed_m_s` at most. Driving forward that gains < 1
cm by odometry in `drive_stall_s` is a bump too (something holds the body where no
end-effector feels it: a wall end between the two spheres), put into the grid 0.15 m ahead.
Stops at a goal, or when no path is left.

`update()` takes the odometry pose in the grid frame and returns the body twist for
/cmd_vel (and whether it explores: drives where the way ahead is new, for `arm_sweep`).
Contacts come in through `on_contact()` (base-frame point and normal, as in
ubot5_interfaces/ContactEvent), stamped with the pose at which they were sensed.

Where the directions come from is a guide: `PlannerGuide` owns a HarmonicPlanner (the
in-process experiment: insert, solve, descend), `streamline_guide.PathGuide` follows the
planner node's published streamline (the navigator node: the planner node inserts the
contacts itself and publishes a new path, which `replan` waits for).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from ubot5_force.contact_detector import END_EFFECTOR_RADIUS_M
from ubot5_force.sliding_contact import SlidingContactConfig, SlidingNormal

from ubot5_planner.border_localizer import BorderLocalizer, BorderLocalizerConfig, LocalizerError
from ubot5_planner.bump_obstacles import BumpError, contact_in_grid_frame
from ubot5_planner.planner import HarmonicPlanner
from ubot5_planner.potential_field import NoPathError

DRIVEN_SPACING_M = 0.05
STALL_CONTACT_AHEAD_M = 0.15  # a stall is put into the grid as a wall this far ahead [m]
RETRACE_AHEAD_M = 0.1  # reversing heads the rear for the driven path's point this far back
STATES = ("idle", "driving", "turning", "bumped", "backing_up", "replanning", "arrived",
          "no_path", "stopped", "error")


def _extend_path(points: list[tuple[float, float]], x_m: float, y_m: float) -> None:
    """Append (x, y) [m] when it lies `DRIVEN_SPACING_M` or more from the last point."""
    if not points or math.hypot(x_m - points[-1][0], y_m - points[-1][1]) >= DRIVEN_SPACING_M:
        points.append((x_m, y_m))


class NavigatorError(ValueError):
    """Bad navigator settings or input."""


@dataclass(frozen=True)
class NavigatorConfig:
    """Speeds [m/s], rates [rad/s], angles [rad], distances [m], times [s]."""

    cruise_speed_m_s: float = 0.2  # where the way ahead was driven before
    explore_speed_m_s: float = 0.045  # where it was not: the next bump may be there
    explore_turn_rate_rad_s: float = 0.3  # turn rate limit there (end-effectors sweep 0.24 m)
    # ... and there no tighter a curve than this radius: turn rate <= speed / radius (0: off).
    # Turning toward a side brings what stands beside the arm in toward it; on a curve of
    # 1.5 m or more the forearm (0.15 m ahead, 0.22 m out) stays inside the strip the swept
    # spheres (0.22 m ahead, out to 0.23 m) felt (README issue 6, "Careful exploring")
    explore_min_turn_radius_m: float = 0.0
    # A sphere pressed from its outer side while exploring (the horizontal sensed force's
    # part toward the body's centre line at least side_touch_force_n and at least its part
    # along x; under the contact threshold it is no bump): something stands beside the arm,
    # a wall end a turn toward that side would bring in to the forearm and wheel (README
    # issue 6, maze 15). No turn toward that side, neither on the drive nor in place, for
    # the next side_touch_clear_m of forward travel, from the sphere past the wheels
    # (0: off; needs on_sensed_force)
    side_touch_force_n: float = 0.0
    side_touch_clear_m: float = 0.45
    # ... taking, of a sphere that slid along what it touches over this window, only the
    # force's part along the sliding-contact normal (ubot5_force.sliding_contact): friction
    # of a sphere swept outward along a wall ahead points toward the centre line too, and
    # read as a side push it held the turn away from that wall (README issue 6, maze 2)
    # (0: the force as sensed)
    side_touch_slide_window_s: float = 0.0
    driven_ahead_m: float = 0.4  # the way ahead: this far along the heading ...
    driven_tolerance_m: float = 0.1  # ... each point this close to the path driven so far
    turn_gain_per_s: float = 1.5
    max_turn_rate_rad_s: float = 0.8
    turn_in_place_rad: float = 0.7
    resume_drive_rad: float = 0.25
    turn_in_place_rate_rad_s: float = 0.3
    # turning in place keeps its direction while the error is above this; pi: off (the
    # default: with 1.6 maze 1 turned in place against a wall for 880 s, README issue 6)
    turn_commit_rad: float = math.pi
    # Turning in place that gains < turn_stall_rad of yaw in turn_stall_s (0: off) is blocked
    # (an arm or the body resting on a wall, or a heading error flipping sign about 180 deg):
    # it turns the other way round; blocked that way too, it backs up and re-plans. While
    # backing up, a blocked turn in place ends the back-up, unless it has not reversed
    # backup_distance_m yet: then it reverses straight from there (retracing a path driven
    # that ended in a turn in place would turn in place again, and the same stall follow).
    turn_stall_s: float = 3.0
    turn_stall_rad: float = 0.05
    linear_accel_m_s2: float = 0.4
    linear_decel_m_s2: float = 1.0
    bump_decel_m_s2: float = 3.0
    angular_accel_rad_s2: float = 3.0
    backup_distance_m: float = 0.15
    backup_speed_m_s: float = 0.1
    backup_turn_gain_per_s: float = 1.5  # steer back along the path driven; 0: straight
    # ... turning at most this fast while reversing (the arms and rear corners sweep); where
    # the path driven turns by more than turn_in_place_rad it stops and turns in place
    backup_max_turn_rate_rad_s: float = 0.3
    stop_settle_s: float = 0.4
    stopped_speed_m_s: float = 0.02
    max_contacts_per_bump: int = 4
    turn_clearance_m: float = 0.34  # end-effector sweep 0.28 m + margin
    max_backup_distance_m: float = 0.35
    backup_stall_s: float = 2.0  # reversing that gains < 1 cm in this long ends (blocked behind)
    drive_stall_s: float = 1.5  # driving that gains < 1 cm in this long is a bump (0: off)
    # A drive stall goes to the end-effector whose horizontal sensed force (`on_sensed_force`)
    # changed by at least this much over the stall's last drive_stall_s + 1 s, along that
    # change (0: off; below the contact threshold: a sphere on a wall its joints' static
    # friction carries, README issue 8); else ahead of the centre
    stall_attribution_n: float = 0.5
    end_effector_radius_m: float = END_EFFECTOR_RADIUS_M
    wall_patch_half_length_m: float = 0.25  # a contact stands for this much wall each side
    approach_speed_m_s: float = 0.2  # = cruise: no slow-down
    approach_distance_m: float = 0.5
    # The stall rules' progress and the distance reversed: False, any motion by odometry
    # (wheel servos never roll against the command); True, only motion along the heading the
    # way commanded (forward driving, backward reversing): a balancing base held at its body
    # pitches onto the obstacle and its axle rolls the other way (README, issue 8)
    progress_along_heading: bool = False
    # PlannerGuide (in-process planner) only: steer by the gradient continuous in position
    # (PotentialField.smooth_descent_direction); False: by the bilinear interpolation's own,
    # which jumps where its patches meet (README issue 6, maze 10)
    smooth_heading: bool = True

    def __post_init__(self):
        for name, value in self.__dict__.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise NavigatorError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.cruise_speed_m_s <= 0 or self.backup_speed_m_s <= 0:
            raise NavigatorError("cruise and backup speeds must be > 0")
        if self.resume_drive_rad >= self.turn_in_place_rad:
            raise NavigatorError("resume_drive_rad must be below turn_in_place_rad")
        if self.max_backup_distance_m < self.backup_distance_m:
            raise NavigatorError("max_backup_distance_m must be >= backup_distance_m")
        if self.approach_speed_m_s <= 0 or self.explore_speed_m_s <= 0:
            raise NavigatorError("approach_speed_m_s and explore_speed_m_s must be > 0")
        if self.side_touch_force_n > 0 and self.side_touch_clear_m <= 0:
            raise NavigatorError("side_touch_clear_m must be > 0 with side_touch_force_n on")


@dataclass
class Contact:
    point_base_m: np.ndarray
    normal_base: np.ndarray
    pose: tuple[float, float, float]
    arm: str = ""


@dataclass
class NavigatorOutput:
    linear_m_s: float
    angular_rad_s: float
    state: str
    message: str = ""
    replanned: bool = False
    exploring: bool = False  # driving where the way ahead is new (the arms may sweep)


@dataclass
class _Ramp:
    value: float = 0.0

    def toward(self, target: float, up: float, down: float, dt: float) -> float:
        step = (up if abs(target) > abs(self.value) and target * self.value >= 0 else down) * dt
        self.value += float(np.clip(target - self.value, -step, step))
        return self.value


@dataclass
class NavigatorStats:
    bumps: int = 0
    distance_m: float = 0.0
    elapsed_s: float = 0.0
    replans: int = 0
    inserted_contacts: int = 0
    turn_stalls: int = 0  # turns in place that got nowhere (see NavigatorConfig.turn_stall_s)
    side_touches: int = 0  # side guards begun (see NavigatorConfig.side_touch_force_n)
    side_slides: int = 0  # side pushes read as a slide's friction instead (no guard)


class PlannerGuide:
    """Directions from an in-process HarmonicPlanner. With a `localizer` the planner's grid
    is the map frame and the navigator's poses are odometry: positions go into the map with
    the localizer's offset, bumps on the border move that offset (`border_localizer`), and
    `path_m` comes back in the odom frame (`path_map_m`: the same in the grid's). Without
    one the two frames are the same (a localizer that is not `enabled`)."""

    def __init__(self, planner: HarmonicPlanner, goal_tolerance_m: float = 0.15,
                 smooth_heading: bool = True, localizer: BorderLocalizer | None = None):
        self.planner = planner
        self.goal_tolerance_m = goal_tolerance_m
        self.smooth_heading = smooth_heading
        self.localizer = localizer or BorderLocalizer(planner.geometry,
                                                      BorderLocalizerConfig(enabled=False))
        self.path_m = np.zeros((0, 2))
        self.path_map_m = np.zeros((0, 2))
        self.solve_times_s: list[float] = []
        self.last_message = ""

    def pose_in_map(self, pose_odom):
        """(x, y, yaw) in the planner's grid frame from the navigator's odometry pose."""
        return self.localizer.pose_in_map(pose_odom)

    def heading(self, x_m: float, y_m: float) -> float:
        """Descent heading [rad] at a position: with `smooth_heading` continuous in it
        (`PotentialField.smooth_descent_direction`), else the bilinear interpolation's own;
        raises NoPathError."""
        field = self.planner.field()
        x_m, y_m, _ = self.pose_in_map((x_m, y_m, 0.0))
        if self.smooth_heading:
            return field.smooth_descent_direction(x_m, y_m).heading_rad
        return field.descent_direction(x_m, y_m).heading_rad

    def insert(self, contacts: list[Contact]) -> int:
        inserted = 0
        for contact in contacts:
            try:
                self.localizer.observe_contact(contact.point_base_m, contact.normal_base,
                                               contact.pose)
                self.planner.insert_contact(contact.point_base_m, contact.normal_base,
                                            self.pose_in_map(contact.pose))
                inserted += 1
            except (BumpError, LocalizerError) as exc:
                self.last_message = f"contact not inserted: {exc}"
        return inserted

    def replan(self, now_s: float, pose) -> bool | None:
        """True: a path from here; False: no path; None: not ready yet."""
        x_m, y_m, _ = self.pose_in_map(pose)
        plan = self.planner.plan(x_m, y_m)
        field = self.planner.field()
        self.solve_times_s.append(self.planner.last_solve_s)
        self.path_map_m = plan.path_m
        self.path_m = self.localizer.points_in_odom(plan.path_m)
        self.last_message = plan.message
        return not plan.no_path and field.reachable_from(x_m, y_m)

    def at_goal(self, x_m: float, y_m: float) -> bool:
        x_m, y_m, _ = self.pose_in_map((x_m, y_m, 0.0))
        if self.planner.field().at_goal(x_m, y_m):
            return True
        tol = self.goal_tolerance_m
        return any(math.hypot(x_m - gx, y_m - gy) <= tol for gx, gy in self.planner.grid.goals_m)


class Navigator:
    def __init__(self, guide, config: NavigatorConfig | None = None):
        """`guide`: PlannerGuide, PathGuide or anything with heading / insert / replan /
        at_goal (see PlannerGuide)."""
        self.guide = guide
        self.config = config or NavigatorConfig()
        self.state = "idle"
        self.message = ""
        self.stats = NavigatorStats()
        self._linear = _Ramp()
        self._angular = _Ramp()
        self._contacts: list[Contact] = []
        self._last_pose: tuple[float, float, float] | None = None
        self._last_time: float | None = None
        self._start_time: float | None = None
        self._state_since = 0.0
        self._backup_from: tuple[float, float] | None = None
        self._along_m = 0.0  # odometry path along the heading, forward positive [m]
        self._backup_from_along = 0.0
        self._backup_progress = (0.0, 0.0)  # (distance reversed [m], when it last grew [s])
        self._wall_points: list[tuple[float, float]] = []  # felt walls, grid frame [m]
        self._wall_tangents: list[tuple[float, float]] = []
        self._driven: list[tuple[float, float]] = []  # the path driven, every 5 cm [m]
        # the path driven forward less the stretches back-ups reversed along: the way a
        # back-up retraces (a back-up's own path leads back toward the wall it left)
        self._retreat: list[tuple[float, float]] = []
        self.stall_contact: Contact | None = None  # the last stall bump (for the node to send)
        # (stamp [s], horizontal sensed force (2,) [N], end-effector centre (3,) [m]) per arm
        self._sensed: dict[str, deque[tuple[float, np.ndarray, np.ndarray]]] = {}
        # x, y [m], since [s], _along_m then [m]
        self._drive_progress: tuple[float, float, float, float] | None = None
        self._retrace = 0  # reversing: index of the driven path's point the rear heads for
        self._exploring = False  # this cycle drives where the way ahead is new
        self._backup_turning = False  # reversing: turning in place onto the path driven
        self._turn_sign = 0.0  # turning in place: the direction it began in (+1 left)
        self._turn_forced = False  # ... kept to the end of the turn (after a turn stall)
        self._backup_straight = False  # this back-up reverses straight (its turn was blocked)
        self._turn_progress: tuple[float, float] | None = None  # (yaw [rad], since [s])
        # side (+1 left, -1 right) -> forward travel left before turns toward it are free [m]
        self._side_guards: dict[float, float] = {}
        self._side_slides: dict[str, SlidingNormal] = {}  # per arm (side_touch_slide_window_s)
        self._sliding_arms: set[str] = set()  # ... whose side push is a slide's friction now

    # -- commands ----------------------------------------------------------------------------
    def start(self, now_s: float, pose) -> None:
        """Begin (or resume) crossing from the pose (x, y, yaw) in the grid frame."""
        self._check_pose(pose)
        self._start_time = now_s if self._start_time is None else self._start_time
        self._last_time = now_s
        self._last_pose = tuple(float(v) for v in pose)
        self._replan(now_s, pose)

    def stop(self, now_s: float) -> None:
        self._set("stopped", now_s, "stopped on request")

    def on_contact(self, point_base_m, normal_base, pose, arm: str = "") -> bool:
        """A contact sensed at `pose` (odometry when it was sensed); True if taken."""
        if self.state not in ("driving", "turning", "bumped", "backing_up"):
            return False
        self._check_pose(pose)
        if len(self._contacts) >= self.config.max_contacts_per_bump:
            return False
        self._contacts.append(Contact(np.asarray(point_base_m, float),
                                      np.asarray(normal_base, float),
                                      tuple(float(v) for v in pose), arm))
        try:
            point, normal = contact_in_grid_frame(point_base_m, normal_base, *pose)
            self._wall_points.append(point)
            self._wall_tangents.append((-normal[1], normal[0]))
        except BumpError:
            pass  # no wall direction: the guide reports it when inserting
        if self.state in ("driving", "turning"):
            self.stats.bumps += 1
            self.state = "bumped"
            self.message = f"bump at the {arm or 'an'} end-effector"
            self._state_since = math.nan  # set at the next update
        return True

    # -- control cycle -----------------------------------------------------------------------
    def update(self, now_s: float, pose) -> NavigatorOutput:
        """One control cycle: odometry pose (x, y, yaw) [m, m, rad] in the grid frame."""
        self._check_pose(pose)
        x, y, yaw = (float(v) for v in pose)
        dt = 0.0 if self._last_time is None else max(0.0, now_s - self._last_time)
        if self._last_pose is not None and self.state not in ("idle",):
            self.stats.distance_m += math.hypot(x - self._last_pose[0], y - self._last_pose[1])
        if self._last_pose is not None:
            last_x, last_y, last_yaw = self._last_pose
            mid_yaw = last_yaw + math.remainder(yaw - last_yaw, 2 * math.pi) / 2
            step_along = (x - last_x) * math.cos(mid_yaw) + (y - last_y) * math.sin(mid_yaw)
            self._along_m += step_along
            self._clear_side_guards(step_along)
        self._last_pose, self._last_time = (x, y, yaw), now_s
        if self.state != "idle":
            _extend_path(self._driven, x, y)
        if self.state in ("driving", "turning"):
            _extend_path(self._retreat, x, y)
        if self._start_time is not None and self.state not in ("arrived", "no_path", "stopped",
                                                                "error", "idle"):
            self.stats.elapsed_s = now_s - self._start_time
        if math.isnan(self._state_since):
            self._state_since = now_s
        replanned = False
        self._exploring = False
        target_v, target_w = 0.0, 0.0
        if self.state in ("driving", "turning"):
            if self.guide.at_goal(x, y):
                self._set("arrived", now_s, "at the goal")
            elif self._blocked_ahead(now_s, x, y):
                self._stall_bump(now_s, (x, y, yaw))
            elif self.state == "turning" and self._turn_stalled(now_s, yaw):
                self.stats.turn_stalls += 1
                if self._turn_forced:
                    self._set("bumped", now_s, "blocked turning in place either way")
                else:
                    self._turn_sign = -self._turn_sign
                    self._turn_forced = True
                    self.message = "blocked turning in place: turning the other way round"
            else:
                target_v, target_w = self._follow(now_s, x, y, yaw)
        elif self.state == "bumped":
            moving = abs(self._linear.value) > self.config.stopped_speed_m_s
            if not moving and now_s - self._state_since >= self.config.stop_settle_s:
                self._backup_from = (x, y)
                self._backup_from_along = self._along_m
                self._backup_progress = (0.0, now_s)
                self._retrace = len(self._retreat) - 1
                self._backup_turning = False
                self._backup_straight = False
                self._set("backing_up", now_s, "backing up")
        elif self.state == "backing_up":
            c = self.config
            if c.progress_along_heading:
                travelled = max(0.0, self._backup_from_along - self._along_m)
            else:
                travelled = math.hypot(x - self._backup_from[0], y - self._backup_from[1])
            if travelled >= self._backup_progress[0] + 0.01:
                self._backup_progress = (travelled, now_s)
            if self._backup_straight:
                target_w, retraced, in_place = 0.0, False, False
            else:
                target_w, retraced, in_place = self._backup_turn(x, y, yaw)
            del self._retreat[self._retrace + 1:]  # reversed along: no way back any more
            turn_blocked = False
            if in_place:
                self._backup_progress = (self._backup_progress[0], now_s)
                turn_blocked = self._turn_stalled(now_s, yaw)
                self.stats.turn_stalls += turn_blocked
                if turn_blocked and travelled < c.backup_distance_m:
                    self._backup_straight, turn_blocked = True, False
                    target_w, in_place = 0.0, False
                    self.message = "backing up: turn blocked, reversing straight"
            else:
                self._turn_progress = None
            stalled = now_s - self._backup_progress[1] >= c.backup_stall_s or turn_blocked
            if stalled or retraced or travelled >= c.max_backup_distance_m or (
                    travelled >= c.backup_distance_m
                    and self.wall_clearance_m(x, y) >= c.turn_clearance_m):
                self.stats.inserted_contacts += self.guide.insert(self._contacts)
                self._contacts.clear()
                self._side_guards.clear()  # the bump's walls are in the grid now
                self._replan(now_s, (x, y, yaw))
                replanned = True
            elif not in_place:
                target_v = -self.config.backup_speed_m_s
        elif self.state == "replanning":
            replanned = self._replan(now_s, (x, y, yaw))
        c = self.config
        decel = c.bump_decel_m_s2 if self.state == "bumped" else c.linear_decel_m_s2
        v = self._linear.toward(target_v, c.linear_accel_m_s2, decel, dt)
        w = self._angular.toward(target_w, c.angular_accel_rad_s2, c.angular_accel_rad_s2, dt)
        if self.state in ("arrived", "no_path", "stopped", "error", "idle"):
            v = self._linear.toward(0.0, c.linear_decel_m_s2, c.linear_decel_m_s2, dt)
            w = self._angular.toward(0.0, c.angular_accel_rad_s2, c.angular_accel_rad_s2, dt)
        return NavigatorOutput(v, w, self.state, self.message, replanned,
                               self._exploring and self.state == "driving")

    # -- internals ---------------------------------------------------------------------------
    def _follow(self, now_s: float, x: float, y: float, yaw: float) -> tuple[float, float]:
        try:
            heading = self.guide.heading(x, y)
        except NoPathError as exc:
            self._set("no_path", now_s, str(exc))
            return 0.0, 0.0
        error = math.remainder(heading - yaw, 2 * math.pi)
        c = self.config
        toward_guard = math.copysign(1.0, error) in self._side_guards
        if self.state == "driving" and abs(error) > c.turn_in_place_rad and not toward_guard:
            self._set("turning", now_s, "turning in place")
        elif self.state == "turning" and abs(error) < c.resume_drive_rad:
            self._set("driving", now_s, "following the streamline")
        if self.state == "turning":
            rate = self._turn_in_place_rate(error)
            if math.copysign(1.0, rate) not in self._side_guards:
                return 0.0, rate
            self._set("driving", now_s, "side touched: no turn that way yet")
        known = self.driven_ahead(x, y, yaw)
        self._exploring = not known
        speed = c.cruise_speed_m_s if known else min(c.explore_speed_m_s, c.cruise_speed_m_s)
        w_max = c.max_turn_rate_rad_s if known else min(c.explore_turn_rate_rad_s,
                                                         c.max_turn_rate_rad_s)
        if c.approach_speed_m_s < speed and self.wall_clearance_m(x, y) < c.approach_distance_m:
            speed = c.approach_speed_m_s
        if not known and c.explore_min_turn_radius_m > 0:
            w_max = min(w_max, speed / c.explore_min_turn_radius_m)
        w = float(np.clip(c.turn_gain_per_s * error, -w_max, w_max))
        if w != 0.0 and math.copysign(1.0, w) in self._side_guards:
            w = 0.0
        return speed, w

    def on_sensed_force(self, arm: str, stamp_s: float, force_n, end_effector_centre_m) -> None:
        """An end-effector's sensed force [N] (3,; the horizontal part is used) and its centre
        [m] (3,), base frame, every control cycle: evidence for `stall_attribution_n`."""
        c = self.config
        if c.stall_attribution_n <= 0 and c.side_touch_force_n <= 0:
            return
        f = np.asarray(force_n, dtype=float)
        centre = np.asarray(end_effector_centre_m, dtype=float)
        if f.shape != (3,) or centre.shape != (3,) or not (
                np.isfinite(f).all() and np.isfinite(centre).all() and math.isfinite(stamp_s)):
            raise NavigatorError("sensed force: need a finite 3-vector force, centre and stamp")
        if c.side_touch_force_n > 0:
            self._side_touch(arm, stamp_s, f, centre)
        if c.stall_attribution_n <= 0:
            return
        window = self._sensed.setdefault(arm, deque())
        window.append((float(stamp_s), f[:2].copy(), centre.copy()))
        while window[0][0] < stamp_s - c.drive_stall_s - 1.0:
            window.popleft()

    def _side_touch(self, arm: str, stamp_s: float, force_n: np.ndarray,
                    centre_m: np.ndarray) -> None:
        """A side guard (see `side_touch_force_n`) when the sphere at `centre_m` is pressed
        from its outer side while exploring."""
        c = self.config
        horizontal = np.array([force_n[0], force_n[1], 0.0])
        across = horizontal
        if c.side_touch_slide_window_s > 0:
            across = self._side_force_across_slide(arm, stamp_s, horizontal, centre_m)
        if self.state != "driving" or not self._exploring:
            return
        side = 1.0 if centre_m[1] >= 0 else -1.0
        if not self._pressed_from_outside(side, across):
            if self._pressed_from_outside(side, horizontal):
                if arm not in self._sliding_arms:
                    self._sliding_arms.add(arm)
                    self.stats.side_slides += 1
            else:
                self._sliding_arms.discard(arm)
            return
        self._sliding_arms.discard(arm)
        if side not in self._side_guards:
            self.stats.side_touches += 1
            self.message = (f"pressed from the {'left' if side > 0 else 'right'} side: no turn "
                            f"that way for {c.side_touch_clear_m:.2f} m")
        self._side_guards[side] = c.side_touch_clear_m

    def _pressed_from_outside(self, side: float, force_n: np.ndarray) -> bool:
        """The force's part toward the centre line (the sphere on `side`, +1 left) is at
        least `side_touch_force_n` and its part along x."""
        inward = -side * force_n[1]
        return inward >= self.config.side_touch_force_n and inward >= abs(force_n[0])

    def _side_force_across_slide(self, arm: str, stamp_s: float, force_n: np.ndarray,
                                 centre_m: np.ndarray) -> np.ndarray:
        """The horizontal force [N] (3,) less its part along the sphere's slide (see
        `side_touch_slide_window_s`); as sensed when it did not slide."""
        slide = self._side_slides.get(arm)
        if slide is None:
            slide = self._side_slides[arm] = SlidingNormal(
                SlidingContactConfig(window_s=self.config.side_touch_slide_window_s))
        slide.add(stamp_s, [centre_m[0], centre_m[1], 0.0])
        if not force_n.any():
            return force_n
        normal, angle_rad = slide.normal(force_n)
        return force_n if angle_rad == 0.0 else float(force_n @ normal) * normal

    def _clear_side_guards(self, step_along_m: float) -> None:
        """Forward travel [m] (negative: reversing, which leaves the guards) wears them off."""
        if step_along_m <= 0 or not self._side_guards:
            return
        for side in list(self._side_guards):
            self._side_guards[side] -= step_along_m
            if self._side_guards[side] <= 0:
                del self._side_guards[side]

    def _stall_bump(self, now_s: float, pose) -> None:
        """A drive stall as a bump: at the end-effector whose sensed force changed most over
        the window (see `stall_attribution_n`), else a wall `STALL_CONTACT_AHEAD_M` ahead of
        the centre."""
        c = self.config
        best = None  # (change magnitude [N], arm, change (2,) [N], centre (3,) [m])
        for arm, window in self._sensed.items():
            if not window or window[-1][0] < now_s - 1.0:
                continue  # no recent samples
            first = window[0][1]
            for _, f, centre in window:
                change = f - first
                magnitude = float(np.hypot(*change))
                if magnitude >= c.stall_attribution_n and (best is None or magnitude > best[0]):
                    best = (magnitude, arm, change, centre)
        if best is not None:
            magnitude, arm, change, centre = best
            normal = np.array([change[0], change[1], 0.0]) / magnitude
            self.on_contact(centre - c.end_effector_radius_m * normal, normal, pose, arm)
            self.message = (f"blocked ahead: put at the {arm} end-effector, whose force "
                            f"changed {magnitude:.2f} N")
        else:
            self.on_contact([STALL_CONTACT_AHEAD_M, 0.0, 0.0], [-1.0, 0.0, 0.0], pose, "body")
            self.message = "blocked ahead where no end-effector felt it"
        self.stall_contact = self._contacts[-1]
        self._sensed.clear()

    def _blocked_ahead(self, now_s: float, x: float, y: float) -> bool:
        """Driving forward (speed reference at least `stopped_speed_m_s`) that gains < 1 cm by
        odometry in `drive_stall_s` (with `progress_along_heading`: 1 cm forward along the
        heading): something holds the body where no end-effector feels it (a wall end
        between the spheres)."""
        c = self.config
        anchor = self._drive_progress
        if anchor is None:
            gained = math.inf
        elif c.progress_along_heading:
            gained = self._along_m - anchor[3]
        else:
            gained = math.hypot(x - anchor[0], y - anchor[1])
        if (self.state != "driving" or self._linear.value < c.stopped_speed_m_s
                or gained >= 0.01):
            self._drive_progress = (x, y, now_s, self._along_m)
            return False
        if c.drive_stall_s > 0 and now_s - anchor[2] >= c.drive_stall_s:
            self._drive_progress = None
            return True
        return False

    def driven_ahead(self, x_m: float, y_m: float, yaw_rad: float) -> bool:
        """True when the way ahead (`driven_ahead_m` along the heading, every 5 cm) lies on
        the path driven so far (each point within `driven_tolerance_m` of it): the body has
        been there, so no wall can be; elsewhere the next bump may come any moment."""
        c = self.config
        if len(self._driven) < 2 or c.driven_ahead_m <= 0:
            return c.driven_ahead_m <= 0
        ahead = np.arange(DRIVEN_SPACING_M, c.driven_ahead_m + 1e-9, DRIVEN_SPACING_M)
        probes = np.array([x_m, y_m]) + ahead[:, None] * [math.cos(yaw_rad), math.sin(yaw_rad)]
        driven = np.asarray(self._driven)
        gaps = np.hypot(probes[:, None, 0] - driven[None, :, 0],
                        probes[:, None, 1] - driven[None, :, 1]).min(axis=1)
        return bool((gaps <= c.driven_tolerance_m).all())

    def wall_clearance_m(self, x_m: float, y_m: float) -> float:
        """Distance [m] from (x, y) to the nearest wall patch felt so far (inf: none): each
        contact stands for a straight wall through its point, along its tangent,
        `wall_patch_half_length_m` either way."""
        if not self._wall_points:
            return math.inf
        points = np.asarray(self._wall_points)
        tangents = np.asarray(self._wall_tangents)
        offset = np.array([x_m, y_m]) - points
        along = np.clip((offset * tangents).sum(1), -self.config.wall_patch_half_length_m,
                        self.config.wall_patch_half_length_m)
        return float(np.linalg.norm(offset - along[:, None] * tangents, axis=1).min())

    def _backup_turn(self, x: float, y: float, yaw: float) -> tuple[float, bool, bool]:
        """While reversing, steer the rear back along the path driven before the bump (gain
        `backup_turn_gain_per_s`, at most `backup_max_turn_rate_rad_s`; 0 gain: straight
        back): there is no sensor behind, and only where the body has been is known to be
        clear. Where the rear's heading error exceeds `turn_in_place_rad` (the path driven
        turned in place there) it turns in place until the error is below
        `resume_drive_rad`, as the robot did there: reversing while turning fast sweeps the
        arms and the rear corners off the path driven. Returns the turn rate [rad/s],
        whether the path driven is used up (nothing known behind) and whether it turns in
        place."""
        c = self.config
        driven = self._retreat
        while self._retrace > 0 and math.hypot(driven[self._retrace][0] - x,
                                               driven[self._retrace][1] - y) < RETRACE_AHEAD_M:
            self._retrace -= 1
        tx, ty = driven[self._retrace] if driven else (x, y)
        if self._retrace == 0 and math.hypot(tx - x, ty - y) < RETRACE_AHEAD_M:
            return 0.0, True, False
        if c.backup_turn_gain_per_s == 0.0:
            return 0.0, False, False
        error = math.remainder(math.atan2(ty - y, tx - x) - (yaw + math.pi), 2 * math.pi)
        if self._backup_turning and abs(error) < c.resume_drive_rad:
            self._backup_turning = False
        elif not self._backup_turning and abs(error) > c.turn_in_place_rad:
            self._backup_turning = True
            self._turn_sign = 0.0
        if self._backup_turning:
            return self._turn_in_place_rate(error), False, True
        w_max = min(c.max_turn_rate_rad_s, c.backup_max_turn_rate_rad_s)
        return float(np.clip(c.backup_turn_gain_per_s * error, -w_max, w_max)), False, False

    def _turn_in_place_rate(self, error_rad: float) -> float:
        """Turn rate in place [rad/s] for a heading error: the direction it began in while
        the error is above `turn_commit_rad` (to the end of the turn after a turn stall),
        else toward the error."""
        c = self.config
        if self._turn_sign == 0.0 or (abs(error_rad) < c.turn_commit_rad
                                      and not self._turn_forced):
            self._turn_sign = math.copysign(1.0, error_rad)
        return self._turn_sign * c.turn_in_place_rate_rad_s

    def _turn_stalled(self, now_s: float, yaw_rad: float) -> bool:
        """Turning in place: True when the yaw moved less than `turn_stall_rad` from where
        it was `turn_stall_s` ago (the clock restarts then)."""
        c = self.config
        anchor = self._turn_progress
        if anchor is None or abs(math.remainder(yaw_rad - anchor[0], 2 * math.pi)) >= (
                c.turn_stall_rad):
            self._turn_progress = (yaw_rad, now_s)
            return False
        if c.turn_stall_s > 0 and now_s - anchor[1] >= c.turn_stall_s:
            self._turn_progress = (yaw_rad, now_s)
            return True
        return False

    def _replan(self, now_s: float, pose) -> bool:
        """Ask the guide for a path; True once it answered (path or no path)."""
        if self.state != "replanning":
            self._set("replanning", now_s, "re-planning")
        ready = self.guide.replan(now_s, pose)
        if ready is None:
            return False
        self.stats.replans += 1
        if ready:
            self._set("driving", now_s, "following the streamline")
        else:
            self._set("no_path", now_s, getattr(self.guide, "last_message", "")
                      or "no path to a goal")
        return True

    def _set(self, state: str, now_s: float, message: str) -> None:
        if state != self.state:
            self._turn_sign = 0.0
            self._turn_forced = False
            self._turn_progress = None
        self.state = state
        self.message = message
        self._state_since = now_s

    @staticmethod
    def _check_pose(pose) -> None:
        values = [float(v) for v in pose]
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise NavigatorError("pose must be 3 finite values (x [m], y [m], yaw [rad])")
