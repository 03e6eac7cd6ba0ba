"""ROS 2 node serving the best sensing postures of the arms (thesis chapter 4).

Service `get_sensing_posture` (`ubot5_interfaces/srv/GetSensingPosture`): for an arm ("left"
or "right"), a mode ("force", "velocity" or "bumper") and a plane normal (zero = horizontal),
the best posture over the joint grid (`ubot5_force.posture_search`). Core errors (bad arm,
mode, normal or resolution, a grid too large, no feasible bumper configuration, an unreadable
URDF) are answered with success=false and the message. Results are cached per request and
parameter set; a search at the default 5-degree resolution takes about 2 s.

For the bumper mode, major_axis and minor_axis are those of the force ellipse (the message
gives the velocity ones) and score is the dimensionless hybrid score.

The ROS-free part (`SensingPostureServer`) is what the node wraps, so it can be tested
without a ROS graph.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace

import numpy as np

from ubot5_force.arm_kinematics import SIDES, load_arm
from ubot5_force.posture_search import (
    BUMPER,
    DEFAULT_MAX_CONFIGURATIONS,
    DEFAULT_MIN_SINGULAR_VALUE,
    DEFAULT_RESOLUTION_RAD,
    MODES,
    BumperRestrictions,
    search_best,
    search_bumper,
)

NODE_NAME = "conditioning_node"
SERVICE_NAME = "get_sensing_posture"
CORE_ERRORS = (ValueError, OSError, ET.ParseError, np.linalg.LinAlgError)


@dataclass(frozen=True)
class ServerSettings:
    """The node's parameters."""

    urdf_path: str = ""  # "" = the ubot5_description URDF
    resolution_rad: float = DEFAULT_RESOLUTION_RAD
    max_configurations: int = DEFAULT_MAX_CONFIGURATIONS
    min_singular_value: float = DEFAULT_MIN_SINGULAR_VALUE
    bumper: BumperRestrictions = BumperRestrictions()


@dataclass(frozen=True)
class Answer:
    success: bool
    message: str
    joint_names: tuple = ()
    positions_rad: tuple = ()
    major_axis: float = 0.0
    minor_axis: float = 0.0
    score: float = 0.0


class SensingPostureServer:
    """Validates requests, runs (and caches) the searches; no ROS."""

    def __init__(self, settings: ServerSettings | None = None):
        self.settings = settings or ServerSettings()
        self._cache: dict = {}

    def answer(self, arm: str, mode: str, normal, resolution_rad: float) -> Answer:
        try:
            posture, cached = self._search(arm, mode, normal, resolution_rad)
        except CORE_ERRORS as exc:
            return Answer(success=False, message=f"{type(exc).__name__}: {exc}")
        units = "(m/s)/(rad/s)" if posture.mode == "velocity" else "N/(N m)"
        message = (f"{posture.mode} posture of the {posture.side} arm: score {posture.score:.4g}"
                   f"; force ellipse {posture.force_major:.4g} x {posture.force_minor:.4g} "
                   f"N/(N m), velocity ellipse {posture.velocity_major:.4g} x "
                   f"{posture.velocity_minor:.4g} (m/s)/(rad/s) (major x minor semi-axes; "
                   f"reported axes in {units}); {posture.evaluated} configurations at "
                   f"{math.degrees(posture.resolution_rad):.3g} deg"
                   f"{' (cached)' if cached else f' in {posture.seconds:.2f} s'}")
        return Answer(success=True, message=message, joint_names=tuple(posture.joint_names),
                      positions_rad=tuple(float(v) for v in posture.positions_rad),
                      major_axis=float(posture.major_axis),
                      minor_axis=float(posture.minor_axis), score=float(posture.score))

    def _search(self, arm: str, mode: str, normal, resolution_rad: float):
        arm, mode = arm.strip().lower(), mode.strip().lower()
        if arm not in SIDES:
            raise ValueError(f"arm must be 'left' or 'right', not {arm!r}")
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, not {mode!r}")
        normal = np.asarray(normal, dtype=float)
        if normal.shape != (3,) or not np.all(np.isfinite(normal)):
            raise ValueError(f"plane_normal must be a finite 3-vector, not {normal}")
        plane = None if np.linalg.norm(normal) < 1e-12 else normal / np.linalg.norm(normal)
        if not math.isfinite(resolution_rad) or resolution_rad < 0:
            raise ValueError(f"resolution_rad must be >= 0 (0 = default), not {resolution_rad}")
        s = self.settings
        resolution = resolution_rad or s.resolution_rad
        key = (arm, mode if mode == BUMPER else "best",
               None if plane is None else tuple(np.round(plane, 12)), resolution, s)
        if key in self._cache:
            found = self._cache[key]
            return (found if mode == BUMPER else found[mode]), True
        geom = load_arm(arm, s.urdf_path or None)
        if mode == BUMPER:
            found = search_bumper(geom, s.bumper, resolution, plane, s.max_configurations,
                                  s.min_singular_value)
            self._cache[key] = found
            return found, False
        found = search_best(geom, resolution, plane, max_configurations=s.max_configurations,
                            velocity_min_singular_value=s.min_singular_value)
        self._cache[key] = found
        return found[mode], False


def _describe(text: str):
    from rcl_interfaces.msg import ParameterDescriptor

    return ParameterDescriptor(description=text)


def _make_node_class():
    from rclpy.node import Node

    class ConditioningNode(Node):
        """Declares the parameters and serves `get_sensing_posture`."""

        def __init__(self):
            super().__init__(NODE_NAME)
            b = BumperRestrictions()
            declared = {
                "urdf_path": ("", "URDF to read the arm chain from; empty = ubot5_description's"),
                "resolution_rad": (DEFAULT_RESOLUTION_RAD,
                                   "default joint-grid step [rad] when a request gives 0"),
                "max_configurations": (DEFAULT_MAX_CONFIGURATIONS,
                                       "refuse grids with more configurations than this"),
                "min_singular_value": (DEFAULT_MIN_SINGULAR_VALUE,
                                       "velocity and bumper searches skip configurations with "
                                       "sigma_min(J) below this [m/rad] (singularities)"),
                "bumper.min_height_above_ground_m": (
                    b.min_height_above_ground_m, "end-effector centre at least this high [m]"),
                "bumper.max_height_above_shoulder_m": (
                    b.max_height_above_shoulder_m,
                    "end-effector centre at most this above the shoulder [m]; >= the arm's "
                    "reach (0.4) lifts the limit"),
                "bumper.front_margin_m": (
                    b.front_margin_m, "end-effector centre at least this far ahead of the "
                    "body's front [m]"),
                "bumper.max_ahead_m": (
                    b.max_ahead_m, "end-effector centre at most this far ahead of the body's "
                    "front [m]"),
                "bumper.pan_rad": (b.pan_rad, "pan held fixed in the bumper search [rad]"),
                "bumper.twist_rad": (b.twist_rad, "twist held fixed in the bumper search [rad]"
                                     " (thesis: 0.1 rad outward)"),
                "bumper.force_weight": (
                    b.force_weight, "w in the hybrid score max((F/F*)^(2w), (V/V*)^(2(1-w)))"),
            }
            for name, (default, text) in declared.items():
                self.declare_parameter(name, default, _describe(text))
            self._names = tuple(declared)
            self._server = SensingPostureServer()
            from ubot5_interfaces.srv import GetSensingPosture

            self._service = self.create_service(GetSensingPosture, SERVICE_NAME, self._serve)
            self.get_logger().info(f"serving {SERVICE_NAME}")

        def _settings(self) -> ServerSettings:
            p = {n: self.get_parameter(n).value for n in self._names}
            bumper = replace(BumperRestrictions(),
                             min_height_above_ground_m=float(
                                 p["bumper.min_height_above_ground_m"]),
                             max_height_above_shoulder_m=float(
                                 p["bumper.max_height_above_shoulder_m"]),
                             front_margin_m=float(p["bumper.front_margin_m"]),
                             max_ahead_m=float(p["bumper.max_ahead_m"]),
                             pan_rad=float(p["bumper.pan_rad"]),
                             twist_rad=float(p["bumper.twist_rad"]),
                             force_weight=float(p["bumper.force_weight"]))
            return ServerSettings(urdf_path=str(p["urdf_path"]),
                                  resolution_rad=float(p["resolution_rad"]),
                                  max_configurations=int(p["max_configurations"]),
                                  min_singular_value=float(p["min_singular_value"]),
                                  bumper=bumper)

        def _serve(self, request, response):
            self._server.settings = self._settings()
            n = request.plane_normal
            answer = self._server.answer(request.arm, request.mode, (n.x, n.y, n.z),
                                         float(request.resolution_rad))
            response.success = answer.success
            response.message = answer.message
            response.joint_names = list(answer.joint_names)
            response.positions_rad = list(answer.positions_rad)
            response.major_axis = answer.major_axis
            response.minor_axis = answer.minor_axis
            response.score = answer.score
            if answer.success:  # separate call sites: rclpy fixes a call site's severity
                self.get_logger().info(answer.message)
            else:
                self.get_logger().warning(answer.message)
            return response

    return ConditioningNode


def main(args=None):
    from ubot5_node_support.node_main import run_node

    run_node("conditioning_node", _make_node_class(), startup_errors=(ValueError,), args=args)


if __name__ == "__main__":
    main()
