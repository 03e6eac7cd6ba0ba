"""The maze navigator (thesis 5.2), ROS-free: follows the planner's streamline by touch.

Drives at a constant speed along the steepest-descent direction of the harmonic function,
with a turn rate proportional to the heading error; turns in place (zero speed, constant
turn rate) when the error exceeds `turn_in_place_rad` until it is below `resume_drive_rad`;
ramps the speed references linearly. On a bump (a contact event from a compliant
end-effector) it stops, backs up `backup_distance_m` by odometry along the gradient towards
the high potential (facing downhill, reversing), then inserts every contact sensed since
the bump into the planner, re-plans and goes on. Stops at a goal, or when no path is left.

`update()` takes the odometry pose in the grid frame and returns the body twist for
/cmd_vel. Contacts come in through `on_contact()` (base-frame point and normal, as in
ubot5_interfaces/ContactEvent), stamped with the pose at which they were sensed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ubot5_planner.bump_obstacles import BumpError
from ubot5_planner.planner import HarmonicPlanner
from ubot5_planner.potential_field import NoPathError

STATES = ("idle", "driving", "turning", "bumped", "backing_up", "replanning", "arrived",
          "no_path", "stopped", "error")


class NavigatorError(ValueError):
    """Bad navigator settings or input."""


@dataclass(frozen=True)
class NavigatorConfig:
    """Speeds [m/s], rates [rad/s], angles [rad], distances [m], times [s]."""

    cruise_speed_m_s: float = 0.2
    turn_gain_per_s: float = 1.5
    max_turn_rate_rad_s: float = 0.8
    turn_in_place_rad: float = 0.7
    resume_drive_rad: float = 0.25
    turn_in_place_rate_rad_s: float = 0.6
    linear_accel_m_s2: float = 0.4
    linear_decel_m_s2: float = 1.0
    angular_accel_rad_s2: float = 3.0
    backup_distance_m: float = 0.15
    backup_speed_m_s: float = 0.1
    stop_settle_s: float = 0.4
    stopped_speed_m_s: float = 0.02
    goal_tolerance_m: float = 0.15
    max_contacts_per_bump: int = 4

    def __post_init__(self):
        for name, value in self.__dict__.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise NavigatorError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.cruise_speed_m_s <= 0 or self.backup_speed_m_s <= 0:
            raise NavigatorError("cruise and backup speeds must be > 0")
        if self.resume_drive_rad >= self.turn_in_place_rad:
            raise NavigatorError("resume_drive_rad must be below turn_in_place_rad")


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
    solve_times_s: list = field(default_factory=list)


class Navigator:
    def __init__(self, planner: HarmonicPlanner, config: NavigatorConfig | None = None):
        self.planner = planner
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
        self.path_m = np.zeros((0, 2))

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
        self._last_pose, self._last_time = (x, y, yaw), now_s
        if self._start_time is not None and self.state not in ("arrived", "no_path", "stopped",
                                                                "error", "idle"):
            self.stats.elapsed_s = now_s - self._start_time
        if math.isnan(self._state_since):
            self._state_since = now_s
        replanned = False
        target_v, target_w = 0.0, 0.0
        if self.state in ("driving", "turning"):
            if self._at_goal(x, y):
                self._set("arrived", now_s, "at the goal")
            else:
                target_v, target_w = self._follow(now_s, x, y, yaw)
        elif self.state == "bumped":
            moving = abs(self._linear.value) > self.config.stopped_speed_m_s
            if not moving and now_s - self._state_since >= self.config.stop_settle_s:
                self._backup_from = (x, y)
                self._set("backing_up", now_s, "backing up")
        elif self.state == "backing_up":
            travelled = math.hypot(x - self._backup_from[0], y - self._backup_from[1])
            if travelled >= self.config.backup_distance_m:
                replanned = self._insert_and_replan(now_s, (x, y, yaw))
            else:
                target_v = -self.config.backup_speed_m_s
                target_w = self._backup_turn(x, y, yaw)
        c = self.config
        v = self._linear.toward(target_v, c.linear_accel_m_s2, c.linear_decel_m_s2, dt)
        w = self._angular.toward(target_w, c.angular_accel_rad_s2, c.angular_accel_rad_s2, dt)
        if self.state in ("arrived", "no_path", "stopped", "error", "idle"):
            v = self._linear.toward(0.0, c.linear_decel_m_s2, c.linear_decel_m_s2, dt)
            w = self._angular.toward(0.0, c.angular_accel_rad_s2, c.angular_accel_rad_s2, dt)
        return NavigatorOutput(v, w, self.state, self.message, replanned)

    # -- internals ---------------------------------------------------------------------------
    def _follow(self, now_s: float, x: float, y: float, yaw: float) -> tuple[float, float]:
        try:
            direction = self.planner.field().descent_direction(x, y)
        except NoPathError as exc:
            self._set("no_path", now_s, str(exc))
            return 0.0, 0.0
        error = math.remainder(direction.heading_rad - yaw, 2 * math.pi)
        c = self.config
        if self.state == "driving" and abs(error) > c.turn_in_place_rad:
            self._set("turning", now_s, "turning in place")
        elif self.state == "turning" and abs(error) < c.resume_drive_rad:
            self._set("driving", now_s, "following the streamline")
        if self.state == "turning":
            return 0.0, math.copysign(c.turn_in_place_rate_rad_s, error)
        w = float(np.clip(c.turn_gain_per_s * error, -c.max_turn_rate_rad_s,
                          c.max_turn_rate_rad_s))
        return c.cruise_speed_m_s, w

    def _backup_turn(self, x: float, y: float, yaw: float) -> float:
        """While reversing, keep facing downhill so the motion goes up the gradient."""
        try:
            direction = self.planner.field().descent_direction(x, y)
        except NoPathError:
            return 0.0
        error = math.remainder(direction.heading_rad - yaw, 2 * math.pi)
        if abs(error) > math.pi / 2:
            return 0.0  # facing uphill already: reverse straight
        c = self.config
        return float(np.clip(c.turn_gain_per_s * error, -c.max_turn_rate_rad_s,
                             c.max_turn_rate_rad_s))

    def _insert_and_replan(self, now_s: float, pose) -> bool:
        for contact in self._contacts:
            try:
                self.planner.insert_contact(contact.point_base_m, contact.normal_base,
                                            contact.pose)
                self.stats.inserted_contacts += 1
            except BumpError as exc:
                self.message = f"contact not inserted: {exc}"
        self._contacts.clear()
        self._replan(now_s, pose)
        return True

    def _replan(self, now_s: float, pose) -> None:
        self._set("replanning", now_s, "re-planning")
        field = self.planner.field()
        self.stats.replans += 1
        self.stats.solve_times_s.append(self.planner.last_solve_s)
        plan = self.planner.plan(pose[0], pose[1])
        self.path_m = plan.path_m
        if plan.no_path or not field.reachable_from(pose[0], pose[1]):
            self._set("no_path", now_s, plan.message or "no path to a goal")
            return
        self._set("driving", now_s, "following the streamline")

    def _at_goal(self, x: float, y: float) -> bool:
        if self.planner.field().at_goal(x, y):
            return True
        tol = self.config.goal_tolerance_m
        return any(math.hypot(x - gx, y - gy) <= tol for gx, gy in self.planner.grid.goals_m)

    def _set(self, state: str, now_s: float, message: str) -> None:
        self.state = state
        self.message = message
        self._state_since = now_s

    @staticmethod
    def _check_pose(pose) -> None:
        values = [float(v) for v in pose]
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise NavigatorError("pose must be 3 finite values (x [m], y [m], yaw [rad])")
