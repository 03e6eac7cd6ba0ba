"""Node: the operator console's bridge between ROS and a web page.

Serves the page (plain HTML/JS/CSS from the package's `web/`) over HTTP and talks to it over a
WebSocket on `host`:`port` (`web_server`). At `update_rate_hz` it takes the newest sample of
every stream (`latest_sampler`: no per-message callbacks, so 500 Hz inputs cost little and
nothing queues up), checks it (`message_views`), marks each stream ok / stale / missing / bad
(`stream_health`) and publishes one state message; the map layers go out only when they
change, and a client still busy receiving skips to the newest (`channels`).

Takes (relative names)
  odom (nav_msgs/Odometry), {left,right}_arm/<wrench_topic> (geometry_msgs/WrenchStamped),
  motor_currents, motor_temperatures (sensor_msgs/JointState, effort = A / C),
  {left,right}_arm/compliance_state (ubot5_interfaces/ComplianceState),
  {left,right}_arm/tare_state (ubot5_interfaces/TareState, transient local),
  navigator/status (ubot5_interfaces/NavigatorStatus),
  planner/grid (nav_msgs/OccupancyGrid), planner/potential (sensor_msgs/Image 32FC1),
  planner/path (nav_msgs/Path), planner/start (geometry_msgs/PointStamped),
  planner/goals (geometry_msgs/PoseArray)
Calls
  planner/set_start, planner/set_goals, planner/configure_grid, planner/reset,
  navigator/start, navigator/stop, {left,right}_arm/tare; action grasp (ubot5_interfaces/Grasp)
"""

from __future__ import annotations

import functools
import json
import math
import queue
import time
from dataclasses import dataclass
from pathlib import Path

from action_msgs.msg import GoalStatus
from geometry_msgs.msg import Point, PointStamped, PoseArray, WrenchStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Image, JointState
from std_srvs.srv import Trigger
from ubot5_interfaces.action import Grasp
from ubot5_interfaces.msg import ComplianceState, NavigatorStatus, TareState
from ubot5_interfaces.srv import ConfigureGrid, SetGoals, SetStart
from ubot5_node_support.log_throttle import KeyedThrottle
from ubot5_node_support.node_main import run_node
from ubot5_node_support.parameters import ParameterRangeError, declare_described

from ubot5_console import commands as cmd
from ubot5_console import message_views as views
from ubot5_console.channels import ChannelBoard
from ubot5_console.grasp_progress import (
    CANCELLED,
    FAILED,
    SUCCEEDED,
    GraspProgress,
    GraspProgressError,
)
from ubot5_console.latest_sampler import LatestSampler
from ubot5_console.map_layers import MapLayerError
from ubot5_console.path_cdr import PathCdrError, path_points
from ubot5_console.rolling_history import RollingHistory
from ubot5_console.stream_health import OK, StreamHealth
from ubot5_console.web_server import ConsoleServer, WebServerError

ARMS = ("left", "right")
# Best effort takes both best-effort and reliable publishers.
SAMPLED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The planner publishes its streamline (large, at 2 Hz and after each re-plan) reliable and
# volatile: a transient-local reader would not match it.
PATH_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
LAYERS = ("grid", "potential", "path")
WEB_ROOT = Path(__file__).resolve().parent / "web"
_WARN_PERIOD_S = 5.0


class ParameterValueError(ValueError):
    """A parameter out of its documented domain."""


@dataclass
class _Stream:
    key: str
    sampler: LatestSampler
    convert: object
    health: StreamHealth
    value: object = None
    latched: bool = False


@dataclass
class _PendingCall:
    client_key: int
    request_id: str
    service: str
    future: object
    client: object
    deadline: float


class ConsoleNode(Node):
    def __init__(self):
        super().__init__("console_node")
        p = self._declare_parameters()
        self._p = p
        self._throttle = KeyedThrottle(_WARN_PERIOD_S)
        # Subscriptions that are sampled, never spun (see latest_sampler).
        self._sampler_node = Node(f"{self.get_name()}_sampler", context=self.context)
        self._geometry = None
        self._joint_names: list[str] = []
        self._goals_basis: list[tuple[float, float]] = []
        self._streams = self._create_streams(p)
        self._board = ChannelBoard()
        self._history = RollingHistory(p["history_window_s"])
        self._grasp = GraspProgress()
        self._grasp_version_sent = -1
        self._grasp_handle = None
        self._grasp_request: tuple[int, str] | None = None
        self._seq = 0
        self._tick_ms: list[float] = []
        self._tick_stats = {"p50_ms": None, "max_ms": None}
        self._availability: dict[str, bool] = {}

        self._service_clients = {
            "planner/set_start": self.create_client(SetStart, "planner/set_start"),
            "planner/set_goals": self.create_client(SetGoals, "planner/set_goals"),
            "planner/configure_grid": self.create_client(ConfigureGrid,
                                                         "planner/configure_grid"),
            "planner/reset": self.create_client(Trigger, "planner/reset"),
            "navigator/start": self.create_client(Trigger, "navigator/start"),
            "navigator/stop": self.create_client(Trigger, "navigator/stop"),
        }
        for arm in ARMS:
            name = f"{arm}_arm/tare"
            self._service_clients[name] = self.create_client(Trigger, name)
        self._grasp_client = ActionClient(self, Grasp, "grasp")
        self._pending: list[_PendingCall] = []
        self._commands: queue.SimpleQueue = queue.SimpleQueue()
        self._wake = self.create_guard_condition(self._drain_commands)

        root = Path(p["web_root"]) if p["web_root"] else WEB_ROOT
        self._server = ConsoleServer(p["host"], p["port"], root, self._board, self._history,
                                     self._hello, self._on_command,
                                     lambda text: self.get_logger().info(text))
        try:
            self._server.start()
        except WebServerError as exc:
            raise ParameterValueError(str(exc)) from exc
        self._check_sources()
        self.create_timer(1.0 / p["update_rate_hz"], self._tick)
        self.create_timer(1.0, self._check_sources)
        host = "localhost" if p["host"] in ("127.0.0.1", "::1") else p["host"]
        self.url = f"http://{host}:{self._server.port}/"
        self.get_logger().info(
            f"operator console at {self.url} (updates at {p['update_rate_hz']:g} Hz, "
            f"wrenches from {{arm}}_arm/{p['wrench_topic']})")

    # -- parameters ------------------------------------------------------------------------
    def _declare_parameters(self) -> dict:
        declare = functools.partial(declare_described, self, read_only=True)
        p = {
            "host": declare("host", "127.0.0.1",
                            "address the page is served on (127.0.0.1: this machine only; "
                            "0.0.0.0: every interface, anyone on the network can steer)"),
            "port": declare("port", 8090, "TCP port of the page (0 = any free port)"),
            "web_root": declare("web_root", "", "folder of the page's files; empty = the "
                                "package's web/"),
            "update_rate_hz": declare("update_rate_hz", 20.0,
                                      "state updates sent to the page per second [Hz]",
                                      1.0, 60.0),
            "history_window_s": declare("history_window_s", 30.0,
                                        "time span of the plots [s]", 1.0, 600.0),
            "sensor_stale_after_s": declare(
                "sensor_stale_after_s", 0.5,
                "pose, wrenches, currents and compliance state older than this show as "
                "stale [s]", 0.01, 60.0),
            "temperature_stale_after_s": declare(
                "temperature_stale_after_s", 1.0,
                "motor temperatures (10 Hz) older than this show as stale [s]", 0.01, 60.0),
            "navigator_stale_after_s": declare(
                "navigator_stale_after_s", 2.0,
                "navigator status (2 Hz and on change) older than this shows as stale [s]",
                0.01, 60.0),
            "service_timeout_s": declare("service_timeout_s", 10.0,
                                         "planner and navigator service calls give up after "
                                         "this [s]", 0.1, 600.0),
            "tare_timeout_s": declare("tare_timeout_s", 40.0,
                                      "tare calls give up after this (the tare waits for "
                                      "settled currents) [s]", 0.1, 600.0),
            "wrench_topic": declare("wrench_topic", "wrench_filtered",
                                    "per-arm wrench topic under {arm}_arm/ (wrench_filtered: "
                                    "low-passed, so sampling it at the update rate does not "
                                    "alias; wrench: raw)"),
            "max_grid_cells": declare("max_grid_cells", 1_000_000,
                                      "larger grids are not sent to the page"),
            "max_path_points": declare("max_path_points", 2000,
                                       "the streamline is thinned to at most this many points"),
        }
        if not 0 <= p["port"] <= 65535:
            raise ParameterValueError(f"port {p['port']} outside 0..65535")
        if p["max_grid_cells"] < 1 or p["max_path_points"] < 2:
            raise ParameterValueError("max_grid_cells must be >= 1 and max_path_points >= 2")
        if not p["wrench_topic"] or "/" in p["wrench_topic"]:
            raise ParameterValueError("wrench_topic must be a plain topic name")
        return p

    # -- streams ---------------------------------------------------------------------------
    def _create_streams(self, p: dict) -> dict[str, _Stream]:
        sensor, temps, nav = (p["sensor_stale_after_s"], p["temperature_stale_after_s"],
                              p["navigator_stale_after_s"])
        frame = self._grid_frame
        specs = [
            # The grid first: the frames of the layers below are checked against it.
            ("grid", OccupancyGrid, "planner/grid", LATCHED_QOS, self._convert_grid, None),
            ("potential", Image, "planner/potential", LATCHED_QOS,
             lambda m: views.potential_view(m, self._geometry), None),
            ("path", PathMsg, "planner/path", PATH_QOS, self._convert_path, None),
            ("start", PointStamped, "planner/start", LATCHED_QOS,
             lambda m: views.start_view(m, frame()), None),
            ("goals", PoseArray, "planner/goals", LATCHED_QOS, self._convert_goals, None),
            ("pose", Odometry, "odom", SAMPLED_QOS, lambda m: views.pose_view(m, frame()),
             sensor),
            ("currents", JointState, "motor_currents", SAMPLED_QOS,
             lambda m: views.joint_values_view(m, "motor currents"), sensor),
            ("temperatures", JointState, "motor_temperatures", SAMPLED_QOS,
             lambda m: views.joint_values_view(m, "motor temperatures"), temps),
            ("navigator", NavigatorStatus, "navigator/status", SAMPLED_QOS,
             views.navigator_view, nav),
        ]
        for arm in ARMS:
            specs += [
                (f"{arm}_wrench", WrenchStamped, f"{arm}_arm/{p['wrench_topic']}", SAMPLED_QOS,
                 views.wrench_view, sensor),
                (f"{arm}_compliance", ComplianceState, f"{arm}_arm/compliance_state",
                 SAMPLED_QOS, views.compliance_view, sensor),
                (f"{arm}_tare", TareState, f"{arm}_arm/tare_state", LATCHED_QOS,
                 views.tare_view, None),
            ]
        streams = {}
        for key, msg_type, topic, qos, convert, stale_after in specs:
            sampler = LatestSampler(self._sampler_node, msg_type, topic, qos,
                                    raw=key == "path")
            health = StreamHealth(topic, stale_after if stale_after else math.inf)
            streams[key] = _Stream(key, sampler, convert, health, latched=stale_after is None)
        return streams

    def _grid_frame(self) -> str | None:
        return None if self._geometry is None else self._geometry.frame_id

    def _convert_grid(self, msg):
        geometry, payload = views.grid_view(msg, self._p["max_grid_cells"])
        self._geometry = geometry
        return payload

    def _convert_path(self, raw: bytes):
        if raw[:2] != b"\x00\x01":  # not little-endian CDR: the slow, general way
            return views.path_view(deserialize_message(raw, PathMsg), self._grid_frame(),
                                   self._p["max_path_points"])
        frame_id, points = path_points(raw)
        return views.path_points_view(frame_id, points, self._grid_frame(),
                                      self._p["max_path_points"])

    def _convert_goals(self, msg):
        goals = views.goals_view(msg, self._grid_frame())
        self._goals_basis = [tuple(g) for g in goals]
        return goals

    def _warn(self, key: str, text: str) -> None:
        admitted = self._throttle.admit(key, text)
        if admitted is not None:
            self.get_logger().warning(admitted)

    # -- the update ------------------------------------------------------------------------
    def _tick(self) -> None:
        started = time.perf_counter()
        now = time.time()
        self._seq += 1
        for stream in self._streams.values():
            msg = stream.sampler.take()
            if msg is None:
                continue
            try:
                stream.value = stream.convert(msg)
                stream.health.received(now)
            except (views.MessageError, MapLayerError, PathCdrError) as exc:
                stream.value = None
                if stream.key == "grid":
                    self._geometry = None
                stream.health.rejected(now, str(exc))
                self._warn(stream.key, f"{stream.sampler.resolved_topic}: not shown: {exc}")
            if stream.key in LAYERS:
                layer = stream.value if stream.value is not None else {"invalid": True}
                self._board.set(stream.key, json.dumps({"type": stream.key, **layer}))
        if self._grasp.version != self._grasp_version_sent:
            self._grasp_version_sent = self._grasp.version
            self._board.set("grasp", json.dumps({"type": "grasp", **self._grasp.as_dict()}))
        self._expire_calls()

        health = {key: s.health.status(now) for key, s in self._streams.items()}
        values = {key: s.value for key, s in self._streams.items()
                  if key not in LAYERS and health[key].state == OK}
        self._append_history(now, values)
        state = {"type": "state", "seq": self._seq, "t": round(now, 3),
                 "health": {key: h.as_dict() for key, h in health.items()},
                 "values": values, "joint_names": self._joint_names,
                 "services": self._availability,
                 "stats": {**self._tick_stats, **self._server.client_stats()}}
        self._board.set("state", json.dumps(state))
        self._server.publish()
        self._record_tick_time(1000.0 * (time.perf_counter() - started))

    def _append_history(self, now: float, values: dict) -> None:
        for key in ("currents", "temperatures"):
            for name in values.get(key, {}):
                if name not in self._joint_names:
                    self._joint_names.append(name)

        def column(key):
            data = values.get(key)
            return None if data is None else [data.get(n) for n in self._joint_names]

        forces = [values[f"{arm}_wrench"]["magnitude_n"] if f"{arm}_wrench" in values else None
                  for arm in ARMS]
        self._history.append(round(now, 3), {"f": forces, "i": column("currents"),
                                             "T": column("temperatures")})

    def _record_tick_time(self, ms: float) -> None:
        self._tick_ms.append(ms)
        if len(self._tick_ms) >= self._p["update_rate_hz"]:
            ordered = sorted(self._tick_ms)
            self._tick_stats = {"p50_ms": round(ordered[len(ordered) // 2], 2),
                                "max_ms": round(ordered[-1], 2)}
            self._tick_ms.clear()

    def _check_sources(self) -> None:
        """Once a second: which services answer, and whether the latched streams still have
        a publisher."""
        self._availability = {name: client.service_is_ready()
                              for name, client in self._service_clients.items()}
        self._availability["grasp"] = self._grasp_client.server_is_ready()
        for stream in self._streams.values():
            if stream.latched:
                count = self._sampler_node.count_publishers(stream.sampler.resolved_topic)
                stream.health.source_present(count > 0)

    def _hello(self) -> str:
        p = self._p
        return json.dumps({
            "type": "hello", "node": self.get_fully_qualified_name(),
            "update_rate_hz": p["update_rate_hz"], "history_window_s": p["history_window_s"],
            "arms": list(ARMS), "wrench_topic": p["wrench_topic"],
            "topics": {key: s.sampler.resolved_topic for key, s in self._streams.items()},
            "stale_after_s": {key: (None if math.isinf(s.health.stale_after_s)
                                    else s.health.stale_after_s)
                              for key, s in self._streams.items()}})

    # -- commands from the page ------------------------------------------------------------
    def _on_command(self, client_key: int, request_id: str, command) -> None:
        """Server thread: hand over to the executor."""
        self._commands.put((client_key, request_id, command))
        self._wake.trigger()

    def _reply(self, client_key: int, request_id: str, ok: bool, message: str) -> None:
        text = f"page request {request_id or '-'}: {message}"
        if ok:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        self._server.reply(client_key, {"id": request_id, "ok": ok, "message": message})

    def _drain_commands(self) -> None:
        while True:
            try:
                client_key, request_id, command = self._commands.get_nowait()
            except queue.Empty:
                return
            self._execute(client_key, request_id, command)

    def _execute(self, key: int, rid: str, command) -> None:
        timeout = self._p["service_timeout_s"]
        if isinstance(command, cmd.SetStart):
            self._call(key, rid, "planner/set_start",
                       SetStart.Request(start=Point(x=command.x_m, y=command.y_m)), timeout)
        elif isinstance(command, (cmd.AddGoal, cmd.SetGoals)):
            if isinstance(command, cmd.AddGoal):
                goals = [*self._goals_basis, (command.x_m, command.y_m)]
                if len(goals) > cmd.MAX_GOALS:
                    self._reply(key, rid, False, f"at most {cmd.MAX_GOALS} goals")
                    return
            else:
                goals = list(command.goals)
            request = SetGoals.Request(goals=[Point(x=x, y=y) for x, y in goals])
            if self._call(key, rid, "planner/set_goals", request, timeout):
                self._goals_basis = goals
        elif isinstance(command, cmd.ConfigureGrid):
            self._call(key, rid, "planner/configure_grid", ConfigureGrid.Request(
                size_x_m=command.size_x_m, size_y_m=command.size_y_m,
                resolution_m=command.resolution_m, origin_x_m=command.origin_x_m,
                origin_y_m=command.origin_y_m), timeout)
        elif isinstance(command, cmd.PlannerReset):
            self._call(key, rid, "planner/reset", Trigger.Request(), timeout)
        elif isinstance(command, cmd.NavigatorStart):
            self._call(key, rid, "navigator/start", Trigger.Request(), timeout)
        elif isinstance(command, cmd.NavigatorStop):
            self._call(key, rid, "navigator/stop", Trigger.Request(), timeout)
        elif isinstance(command, cmd.Tare):
            self._call(key, rid, f"{command.arm}_arm/tare", Trigger.Request(),
                       self._p["tare_timeout_s"])
        elif isinstance(command, cmd.GraspStart):
            self._start_grasp(key, rid, command)
        elif isinstance(command, cmd.GraspCancel):
            self._cancel_grasp(key, rid)
        else:
            self._reply(key, rid, False, f"unhandled command {type(command).__name__}")

    def _call(self, key: int, rid: str, service: str, request, timeout_s: float) -> bool:
        client = self._service_clients[service]
        if not client.service_is_ready():
            self._reply(key, rid, False, f"{service} is not available (is its node running?)")
            return False
        future = client.call_async(request)
        pending = _PendingCall(key, rid, service, future, client, time.monotonic() + timeout_s)
        self._pending.append(pending)
        future.add_done_callback(lambda f, pending=pending: self._call_done(pending))
        return True

    def _call_done(self, pending: _PendingCall) -> None:
        if pending not in self._pending:
            return  # timed out already
        self._pending.remove(pending)
        if pending.future.cancelled():
            return
        response = pending.future.result()
        text = response.message or ("done" if response.success else "failed")
        self._reply(pending.client_key, pending.request_id, bool(response.success),
                    f"{pending.service}: {text}")

    def _expire_calls(self) -> None:
        now = time.monotonic()
        for pending in [p for p in self._pending if now > p.deadline]:
            self._pending.remove(pending)
            pending.client.remove_pending_request(pending.future)
            pending.future.cancel()
            self._reply(pending.client_key, pending.request_id, False,
                        f"{pending.service}: no answer within the timeout")

    # -- grasp -----------------------------------------------------------------------------
    def _start_grasp(self, key: int, rid: str, command: cmd.GraspStart) -> None:
        if not self._grasp_client.server_is_ready():
            self._reply(key, rid, False, "the grasp action server is not available")
            return
        try:
            self._grasp.sending()
        except GraspProgressError as exc:
            self._reply(key, rid, False, str(exc))
            return
        x, y, z = command.object_center
        goal = Grasp.Goal(use_object_center=command.use_object_center,
                          object_center=Point(x=x, y=y, z=z),
                          object_height_m=command.object_height_m,
                          residual_threshold=command.residual_threshold,
                          max_probes=command.max_probes,
                          squeeze_force_n=command.squeeze_force_n,
                          lift_height_m=command.lift_height_m)
        self._grasp_request = (key, rid)
        future = self._grasp_client.send_goal_async(goal, feedback_callback=self._grasp_feedback)
        future.add_done_callback(self._grasp_goal_response)

    def _grasp_goal_response(self, future) -> None:
        key, rid = self._grasp_request
        handle = future.result()
        if handle is None or not handle.accepted:
            self._grasp.rejected("the grasp server rejected the goal")
            self._reply(key, rid, False, "grasp: rejected by the server")
            return
        self._grasp_handle = handle
        self._grasp.accepted()
        self._reply(key, rid, True, "grasp: accepted")
        handle.get_result_async().add_done_callback(self._grasp_result)

    def _grasp_feedback(self, feedback_msg) -> None:
        self._grasp.feedback(views.grasp_feedback_row(feedback_msg.feedback))

    def _grasp_result(self, future) -> None:
        wrapped = future.result()
        result = views.grasp_result_view(wrapped.result)
        if wrapped.status == GoalStatus.STATUS_CANCELED:
            outcome = CANCELLED
        elif wrapped.status == GoalStatus.STATUS_SUCCEEDED and result["success"]:
            outcome = SUCCEEDED
        else:
            outcome = FAILED
        self._grasp.finished(outcome, result, result["reason"])
        self._grasp_handle = None
        self.get_logger().info(f"grasp {outcome}: {result['reason'] or 'no reason given'}")

    def _cancel_grasp(self, key: int, rid: str) -> None:
        try:
            self._grasp.cancelling()
        except GraspProgressError as exc:
            self._reply(key, rid, False, str(exc))
            return
        self._grasp_handle.cancel_goal_async().add_done_callback(
            lambda f: self._cancel_answered(key, rid, f))

    def _cancel_answered(self, key: int, rid: str, future) -> None:
        if future.result().goals_canceling:
            self._reply(key, rid, True, "grasp: cancelling")
        else:
            self._grasp.cancel_refused()
            self._reply(key, rid, False, "grasp: the server refused to cancel")

    def destroy_node(self):
        self._server.quiet()  # the context may be shut down already (Ctrl-C)
        self._server.stop()
        self._sampler_node.destroy_node()
        return super().destroy_node()


def main(args=None) -> None:
    run_node("console_node", ConsoleNode,
             startup_errors=(ParameterValueError, ParameterRangeError), args=args)


if __name__ == "__main__":
    main()
