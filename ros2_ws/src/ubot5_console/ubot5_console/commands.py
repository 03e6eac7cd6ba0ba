"""What the page may ask for, checked before anything reaches ROS."""

from __future__ import annotations

import math
from dataclasses import dataclass

ARMS = ("left", "right")
MAX_GOALS = 64
MAX_GRID_SIDE_M = 100.0
MAX_GRID_CELLS = 1_000_000


class CommandError(ValueError):
    """A request from the page that cannot be carried out as given."""


@dataclass(frozen=True)
class SetStart:
    x_m: float
    y_m: float


@dataclass(frozen=True)
class AddGoal:
    """One more goal, after the planner's current ones."""

    x_m: float
    y_m: float


@dataclass(frozen=True)
class SetGoals:
    """Replaces the planner's goals: ((x [m], y [m]), ...), at least one."""

    goals: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class ConfigureGrid:
    size_x_m: float
    size_y_m: float
    resolution_m: float
    origin_x_m: float
    origin_y_m: float


@dataclass(frozen=True)
class PlannerReset:
    pass


@dataclass(frozen=True)
class NavigatorStart:
    pass


@dataclass(frozen=True)
class NavigatorStop:
    pass


@dataclass(frozen=True)
class Tare:
    arm: str


@dataclass(frozen=True)
class GraspStart:
    """Fields of ubot5_interfaces/Grasp goals; zeros take the server's defaults."""

    use_object_center: bool
    object_center: tuple[float, float, float]
    object_height_m: float
    residual_threshold: float
    max_probes: int
    squeeze_force_n: float
    lift_height_m: float


@dataclass(frozen=True)
class GraspCancel:
    pass


_SIMPLE = {"planner_reset": PlannerReset, "run": NavigatorStart, "stop": NavigatorStop,
           "grasp_cancel": GraspCancel}


def _number(obj: dict, key: str, default: float | None = None, low: float = -math.inf,
            high: float = math.inf) -> float:
    value = obj.get(key, default)
    if value is None:
        raise CommandError(f"'{key}' is missing")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CommandError(f"'{key}' must be a number, not {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise CommandError(f"'{key}' must be finite")
    if not low <= value <= high:
        raise CommandError(f"'{key}' = {value:g} outside [{low:g}, {high:g}]")
    return value


def _point(value, what: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise CommandError(f"{what} must be [x, y] in metres")
    x = _number({"x": value[0]}, "x")
    y = _number({"y": value[1]}, "y")
    return x, y


def parse_command(obj) -> tuple[str, object]:
    """(request id, command) from a decoded JSON object {"id": ..., "cmd": ..., ...}."""
    if not isinstance(obj, dict):
        raise CommandError("a command must be a JSON object")
    request_id = obj.get("id", "")
    if not isinstance(request_id, (str, int)) or isinstance(request_id, bool):
        raise CommandError("'id' must be a string or an integer")
    request_id = str(request_id)[:64]
    name = obj.get("cmd")
    if name in _SIMPLE:
        return request_id, _SIMPLE[name]()
    if name == "set_start":
        return request_id, SetStart(_number(obj, "x_m"), _number(obj, "y_m"))
    if name == "add_goal":
        return request_id, AddGoal(_number(obj, "x_m"), _number(obj, "y_m"))
    if name == "set_goals":
        goals = obj.get("goals")
        if not isinstance(goals, list) or not goals:
            raise CommandError("'goals' must be a non-empty list of [x, y]")
        if len(goals) > MAX_GOALS:
            raise CommandError(f"at most {MAX_GOALS} goals")
        return request_id, SetGoals(tuple(_point(g, "each goal") for g in goals))
    if name == "configure_grid":
        command = ConfigureGrid(
            size_x_m=_number(obj, "size_x_m", low=1e-3, high=MAX_GRID_SIDE_M),
            size_y_m=_number(obj, "size_y_m", low=1e-3, high=MAX_GRID_SIDE_M),
            resolution_m=_number(obj, "resolution_m", low=1e-3, high=MAX_GRID_SIDE_M),
            origin_x_m=_number(obj, "origin_x_m", 0.0),
            origin_y_m=_number(obj, "origin_y_m", 0.0))
        cells = (command.size_x_m / command.resolution_m) * (command.size_y_m
                                                             / command.resolution_m)
        if cells > MAX_GRID_CELLS:
            raise CommandError(f"{cells:.0f} cells: at most {MAX_GRID_CELLS} (coarser "
                               "resolution or a smaller grid)")
        if command.resolution_m > min(command.size_x_m, command.size_y_m):
            raise CommandError("the resolution is larger than the grid")
        return request_id, command
    if name == "tare":
        arm = obj.get("arm")
        if arm not in ARMS:
            raise CommandError(f"'arm' must be one of {ARMS}")
        return request_id, Tare(arm)
    if name == "grasp_start":
        center = obj.get("object_center", [0.0, 0.0, 0.0])
        if not isinstance(center, (list, tuple)) or len(center) != 3:
            raise CommandError("'object_center' must be [x, y, z] in metres")
        center = tuple(_number({"c": c}, "c") for c in center)
        use_center = obj.get("use_object_center", False)
        if not isinstance(use_center, bool):
            raise CommandError("'use_object_center' must be true or false")
        max_probes = _number(obj, "max_probes", 0, 0, 10_000)
        if max_probes != int(max_probes):
            raise CommandError("'max_probes' must be an integer")
        return request_id, GraspStart(
            use_object_center=use_center, object_center=center,
            object_height_m=_number(obj, "object_height_m", 0.0, 0.0, 10.0),
            residual_threshold=_number(obj, "residual_threshold", 0.0, 0.0),
            max_probes=int(max_probes),
            squeeze_force_n=_number(obj, "squeeze_force_n", 0.0, 0.0, 1000.0),
            lift_height_m=_number(obj, "lift_height_m", 0.0, 0.0, 10.0))
    raise CommandError(f"unknown command {name!r}")
