"""One maze crossed through the full node graph over DDS (the maze demo and its integration
test): simulator in drive mode with the maze's walls, motor interface (current gateway),
force estimator, compliance controller, planner node and navigator node, each its own
process, on the caller's ROS domain.

Bumps are the compliance controller's deflection contacts (`contact_sources:=deflection` for
the planner and the navigator), as in the in-process experiment, and the navigator's stall
bumps (source "stall", taken by the planner); the force estimator runs and
publishes its wrenches and contacts beside them.

The side that runs it (`DdsCrossing`, an rclpy node in its own context) only sets the
experiment up as an operator would (walls into the simulator, the bumper posture, grid
geometry, start and goal, navigator/start) and watches: progress from `odom` and
`navigator/status`, the pictures from what the planner published (`planner/grid`,
`planner/path`). The true base path (`/sim/truth/base_pose`) and the true walls are
evaluation only: the robot's nodes never see them. They also score each ContactEvent: how
far its sensed point lies from a true wall (`CrossingResult.contacts`; a bump where there is
no wall is a false one).
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ubot5_experiments.maze.scoring import contact_wall_distance_m
from ubot5_experiments.node_processes import ROOT, Background

ROS2 = ROOT / "scripts" / "bin" / "ros2"
FINAL_STATES = ("arrived", "no_path", "stopped", "error")
FALSE_CONTACT_M = 0.05  # a sensed point farther than this from any true wall: no wall there


@dataclass
class CrossingSettings:
    """Times: simulated [s] unless named wall; rates [Hz]."""

    real_time_factor: float = 0.5
    lockstep_timeout_s: float = 0.0  # > 0: the simulator waits for each current command
    physics_rate_hz: float = 1000.0  # the in-process experiment's rate
    # Sensor samples (and so compliance control cycles): the in-process experiment's control
    # rate; half the simulator's default halves the DDS traffic every node handles.
    publish_rate_hz: float = 250.0
    sim_seed: int = 0
    time_limit_s: float = 900.0
    wall_timeout_s: float = 1800.0  # wall-clock guard against a stalled graph [s]
    grid_cells: int = 75
    cruise_speed_m_s: float | None = None  # None: the navigator's default
    explore_speed_m_s: float | None = None  # where the way is new; None: the navigator's default
    # the compliance node's equilibrium speed: the navigator's arm sweep peaks at 0.11 m/s
    # (the in-process experiment's TrialSettings.sweep_equilibrium_speed_m_s)
    equilibrium_speed_m_s: float = 0.15
    # the compliance node's yield bias [N] (the in-process closed_loop.MAZE_COMPLIANCE's)
    yield_bias_n: float = 2.0
    # the navigator re-arms the compliance node's deflection contacts after each re-plan
    # (the in-process TrialSettings.rearm_detector)
    rearm_contacts: bool = True
    progress_period_wall_s: float = 5.0
    log_dir: Path = ROOT / "results" / "demo_logs"
    # a multi-node parameters file passed to every node after its own (e.g. the careful
    # exploring overlay, maze/careful_profile.py); None: none
    overlay_params_file: Path | None = None


@dataclass
class CrossingResult:
    success: bool
    state: str
    message: str
    time_s: float
    bumps: int
    distance_m: float
    truth_path: np.ndarray
    odom_path: np.ndarray
    labels: np.ndarray | None
    final_path: np.ndarray | None  # the last streamline, in the grid's frame
    log10_phi: np.ndarray | None  # the last planner/potential image
    final_truth_xy: tuple[float, float]
    goal_error_m: float
    wall_time_s: float
    # what ended the crossing: the navigator's final state, the time limit or the wall timeout
    ended_by: str = ""
    logs: dict = field(default_factory=dict)
    # every ContactEvent on /contact_events: time_s (from the start), arm, source,
    # force_n, deflection_m and wall_distance_m (the sensed point from the true walls, by the
    # true base pose: maze/scoring.contact_wall_distance_m; evaluation only)
    contacts: list = field(default_factory=list)
    # the last planner/map_to_odom (the planner's border localization): odom's origin in the
    # grid's frame [m]; (0, 0) without it
    map_to_odom_m: tuple[float, float] = (0.0, 0.0)

    def false_contacts(self, sources=("deflection", "force"),
                       beyond_m: float = FALSE_CONTACT_M) -> list:
        """The contacts of `sources` sensed farther than `beyond_m` from any true wall."""
        return [c for c in self.contacts
                if c["source"] in sources and c["wall_distance_m"] > beyond_m]


def crossing_end(state: str | None, state_elapsed_s: float, sim_s: float, wall_s: float,
                 settings: CrossingSettings) -> str:
    """What ends a crossing now ("" while it goes on): the navigator in a final state, the
    simulated time limit or the wall-clock timeout. Times: `sim_s` simulated since the start,
    `wall_s` wall-clock [s]."""
    if state in FINAL_STATES and state_elapsed_s > 0:
        return f"the navigator ({state})"
    if sim_s >= settings.time_limit_s:
        return f"the time limit ({settings.time_limit_s:g} s simulated)"
    if wall_s >= settings.wall_timeout_s:
        return (f"the wall timeout ({settings.wall_timeout_s:g} s wall, at "
                f"{sim_s / max(wall_s, 1e-9):.2f} of real time)")
    return ""


def _share(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package))


def _bumper_posture() -> dict:
    import yaml

    path = _share("ubot5_force") / "config" / "bumper_posture.yaml"
    data = yaml.safe_load(path.read_text())["bumper_posture"]
    return dict(zip(data["joint_names"], data["positions_rad"]))


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class DdsCrossing:
    """Starts the node graph for `maze` (ubot5_sim.maze_generator.Maze or alike), crosses it,
    stops the graph. `progress(text)` gets a line now and then."""

    def __init__(self, maze, settings: CrossingSettings | None = None, env: dict | None = None,
                 progress=print):
        import os

        self.maze = maze
        self.settings = settings or CrossingSettings()
        self.env = dict(env or os.environ)
        self.progress = progress
        self._procs: dict[str, Background] = {}
        self._lock = threading.Lock()
        self._truth: list[tuple[float, float]] = []
        self._truth_pose = None  # (position [m], orientation xyzw) of the last truth message
        self._contacts: list[dict] = []
        self._t0 = None  # simulated time at navigator/start [s]
        self._odom: list[tuple[float, float]] = []
        self._pose = None
        self._sim_time_s = 0.0
        self._status = None
        self._grid = None
        self._path = None
        self._map_to_odom_m = (0.0, 0.0)
        self._potential = None
        self._joints = None
        self._compliance: dict[str, float] = {}

    # -- processes -------------------------------------------------------------------------
    def _start(self, name: str, command: list[str]) -> None:
        log = Path(self.settings.log_dir) / f"maze_{name}.log"
        self._procs[name] = Background([str(c) for c in command], log, self.env)

    def _launch(self) -> None:
        s, maze = self.settings, self.maze
        size = maze.size_m
        self._start("sim", [ROOT / "scripts" / "sim.sh", "-p", "mode:=drive",
                            "-p", f"seed:={s.sim_seed}",
                            "-p", f"real_time_factor:={s.real_time_factor}",
                            "-p", f"physics_rate_hz:={s.physics_rate_hz}",
                            "-p", f"publish_rate_hz:={s.publish_rate_hz}",
                            "-p", f"lockstep_timeout_s:={s.lockstep_timeout_s}"])
        node = [ROS2, "run"]

        overlay = [] if s.overlay_params_file is None else ["--params-file",
                                                            s.overlay_params_file]

        def params(package, name):
            return (["--ros-args", "--params-file", _share(package) / "config" / f"{name}.yaml"]
                    + overlay)

        self._start("gateway", node + ["ubot5_driver", "motor_interface_node"]
                    + params("ubot5_driver", "motor_interface_node"))
        self._start("estimator", node + ["ubot5_force", "force_estimator_node"]
                    + params("ubot5_force", "force_estimator_node"))
        self._start("compliance", node + ["ubot5_driver", "compliance_controller_node"]
                    + params("ubot5_driver", "compliance_controller_node")
                    + ["-p", "use_sim_time:=true", "-p", "age_reference:=clock",
                       # the navigator's arm sweep (as the in-process experiment's)
                       "-p", f"equilibrium_speed_m_s:={s.equilibrium_speed_m_s}",
                       "-p", f"yield_bias_n:={s.yield_bias_n}"])
        self._start("planner", node + ["ubot5_planner", "planner_node"]
                    + params("ubot5_planner", "planner_node")
                    + ["-p", "use_sim_time:=true", "-p", "contact_sources:=deflection,stall",
                       "-p", f"size_x_m:={size}",
                       "-p", f"size_y_m:={size}", "-p", f"resolution_m:={size / s.grid_cells}",
                       "-p", f"border_inset_m:={maze.thickness_m / 2}",
                       "-p", f"origin_x_m:={maze.origin_m[0]}",
                       "-p", f"origin_y_m:={maze.origin_m[1]}"])
        navigator = (node + ["ubot5_planner", "navigator_node"]
                     + params("ubot5_planner", "navigator_node")
                     + ["-p", "use_sim_time:=true", "-p", "contact_sources:=deflection",
                        "-p", f"rearm_contacts:={str(s.rearm_contacts).lower()}"])
        for name in ("cruise_speed_m_s", "explore_speed_m_s"):  # None: the YAML's
            if (value := getattr(s, name)) is not None:
                navigator += ["-p", f"{name}:={value}"]
        self._start("navigator", navigator)

    def _stop_all(self) -> None:
        for proc in reversed(list(self._procs.values())):
            proc.stop()

    def _check_alive(self) -> None:
        for name, proc in self._procs.items():
            if proc.process.poll() is not None:
                raise RuntimeError(f"{name} exited ({proc.process.returncode}):\n"
                                   + proc.output()[-3000:])

    # -- ROS side --------------------------------------------------------------------------
    def _make_node(self):
        import rclpy
        from geometry_msgs.msg import Point, TransformStamped
        from nav_msgs.msg import OccupancyGrid, Odometry
        from nav_msgs.msg import Path as PathMsg
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import (
            DurabilityPolicy,
            QoSProfile,
            ReliabilityPolicy,
            qos_profile_sensor_data,
        )
        from sensor_msgs.msg import Image, JointState
        from ubot5_interfaces.msg import ComplianceState, ContactEvent, NavigatorStatus

        self._Point = Point
        self._context = rclpy.Context()
        rclpy.init(context=self._context, domain_id=int(self.env.get("ROS_DOMAIN_ID", 0)))
        self._node = rclpy.create_node("maze_crossing_operator", context=self._context)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        reliable = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
        n = self._node
        n.create_subscription(Odometry, "/odom", self._on_odom, qos_profile_sensor_data)
        n.create_subscription(Odometry, "/sim/truth/base_pose", self._on_truth, 10)
        n.create_subscription(NavigatorStatus, "/navigator/status", self._on_status, 10)
        n.create_subscription(OccupancyGrid, "/planner/grid", self._on_grid, latched)
        n.create_subscription(PathMsg, "/planner/path", self._on_path, reliable)
        n.create_subscription(Image, "/planner/potential", self._on_potential, latched)
        n.create_subscription(TransformStamped, "/planner/map_to_odom", self._on_map_to_odom,
                              latched)
        n.create_subscription(JointState, "/joint_states", self._on_joints,
                              qos_profile_sensor_data)
        n.create_subscription(ContactEvent, "/contact_events", self._on_contact,
                              QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
        for arm in ("left", "right"):
            n.create_subscription(ComplianceState, f"/{arm}_arm/compliance_state",
                                  lambda msg, arm=arm: self._on_compliance(arm, msg), 10)
        self._posture_pub = n.create_publisher(JointState, "/joint_position_commands", reliable)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(n)
        self._spinner = threading.Thread(target=self._spin, daemon=True)
        self._spinner.start()

    def _spin(self) -> None:
        while self._context.ok():
            try:
                self._executor.spin_once(timeout_sec=0.05)
            except Exception:  # shutting down
                return

    def _on_odom(self, msg) -> None:
        p = msg.pose.pose.position
        with self._lock:
            self._pose = (p.x, p.y)
            self._sim_time_s = max(self._sim_time_s, _stamp_s(msg.header.stamp))
            if not self._odom or math.dist(self._odom[-1], self._pose) > 0.01:
                self._odom.append(self._pose)

    def _on_truth(self, msg) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        with self._lock:
            self._truth_pose = ((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
            if not self._truth or math.dist(self._truth[-1], (p.x, p.y)) > 0.01:
                self._truth.append((p.x, p.y))

    def _on_status(self, msg) -> None:
        with self._lock:
            self._status = msg

    def _on_grid(self, msg) -> None:
        with self._lock:
            self._grid = msg

    def _on_path(self, msg) -> None:
        with self._lock:
            self._path = np.array([(q.pose.position.x, q.pose.position.y)
                                   for q in msg.poses]).reshape(-1, 2)

    def _on_map_to_odom(self, msg) -> None:
        with self._lock:
            self._map_to_odom_m = (msg.transform.translation.x, msg.transform.translation.y)

    def _on_potential(self, msg) -> None:
        values = np.frombuffer(bytes(msg.data), dtype=np.float32)
        with self._lock:
            self._potential = values.reshape(msg.height, msg.width).copy()

    def _on_joints(self, msg) -> None:
        with self._lock:
            self._joints = dict(zip(msg.name, msg.position))

    def _on_contact(self, msg) -> None:
        with self._lock:
            pose, t0 = self._truth_pose, self._t0
        if pose is None or t0 is None:  # the set-up's contacts (the planner resets them)
            return
        point = (msg.contact_point.x, msg.contact_point.y, msg.contact_point.z)
        try:
            distance = contact_wall_distance_m(self.maze, point, *pose)
        except ValueError:
            distance = math.nan
        record = {"time_s": _stamp_s(msg.header.stamp) - t0, "arm": msg.arm,
                  "source": msg.source, "force_n": msg.force_magnitude_n,
                  "deflection_m": msg.deflection_m, "wall_distance_m": distance}
        with self._lock:
            self._contacts.append(record)

    def _on_compliance(self, arm: str, msg) -> None:
        with self._lock:
            self._compliance[arm] = _stamp_s(msg.header.stamp)

    def _call(self, srv_type, name: str, request, timeout_s: float = 30.0):
        client = self._node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise RuntimeError(f"service {name} not available after {timeout_s:.0f} s")
            future = client.call_async(request)
            deadline = time.monotonic() + timeout_s
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.02)
            if not future.done():
                raise RuntimeError(f"service {name} did not answer in {timeout_s:.0f} s")
            return future.result()
        finally:
            self._node.destroy_client(client)

    def _wait(self, what: str, ready, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._check_alive()
            with self._lock:
                if ready():
                    return
            time.sleep(0.1)
        raise RuntimeError(f"timed out after {timeout_s:.0f} s waiting for {what}")

    # -- the crossing ----------------------------------------------------------------------
    def _set_up(self) -> None:
        from sensor_msgs.msg import JointState
        from std_srvs.srv import Trigger
        from ubot5_interfaces.srv import SetGoals, SetStart, SpawnWalls

        maze = self.maze
        self._wait("the simulator's joint_states", lambda: self._joints is not None, 60.0)
        walls = SpawnWalls.Request(x0=[s.x0 for s in maze.segments],
                                   y0=[s.y0 for s in maze.segments],
                                   x1=[s.x1 for s in maze.segments],
                                   y1=[s.y1 for s in maze.segments],
                                   thickness_m=maze.thickness_m, height_m=maze.height_m)
        answer = self._call(SpawnWalls, "/sim/spawn_walls", walls)
        if not answer.success:
            raise RuntimeError(f"spawn_walls: {answer.message}")
        self.progress(f"[maze] {len(maze.segments)} walls spawned; arms to the bumper posture")
        posture = _bumper_posture()
        command = JointState(name=list(posture), position=list(posture.values()))
        deadline = time.monotonic() + 120.0
        while True:
            self._posture_pub.publish(command)
            time.sleep(0.2)
            with self._lock:
                error = max(abs(self._joints.get(n, math.inf) - q) for n, q in posture.items())
            if error < 0.05:
                break
            if time.monotonic() > deadline:
                raise RuntimeError(f"the arms did not reach the bumper posture ({error:.2f} rad)")
            self._check_alive()
        self._wait("both arms' compliance_state",
                   lambda: len(self._compliance) == 2, 60.0)
        self._wait("the planner's grid", lambda: self._grid is not None, 60.0)
        goal = self._Point(x=float(maze.goal_m[0]), y=float(maze.goal_m[1]))
        answer = self._call(SetGoals, "/planner/set_goals", SetGoals.Request(goals=[goal]))
        if not answer.success:
            raise RuntimeError(f"set_goals: {answer.message}")
        start = self._Point(x=float(maze.start_m[0]), y=float(maze.start_m[1]))
        answer = self._call(SetStart, "/planner/set_start", SetStart.Request(start=start))
        if not answer.success:
            raise RuntimeError(f"set_start: {answer.message}")
        answer = self._call(Trigger, "/planner/reset", Trigger.Request())  # set-up contacts out
        if not answer.success:
            raise RuntimeError(f"planner/reset: {answer.message}")
        with self._lock:
            self._path = None
        self._wait("a streamline from the planner", lambda: self._path is not None
                   and len(self._path) > 1, 60.0)
        with self._lock:
            self._t0 = self._sim_time_s
        answer = self._call(Trigger, "/navigator/start", Trigger.Request())
        if not answer.success:
            raise RuntimeError(f"navigator/start: {answer.message}")
        self.progress(f"[maze] navigator started: {answer.message}")

    def run(self) -> CrossingResult:
        s = self.settings
        wall_start = time.monotonic()
        self._launch()
        try:
            self._make_node()
            self._set_up()
            with self._lock:
                t0 = self._t0
            next_report = 0.0
            while True:
                self._check_alive()
                with self._lock:
                    status, pose, now = self._status, self._pose, self._sim_time_s - t0
                wall = time.monotonic() - wall_start
                if wall >= next_report:
                    next_report = wall + s.progress_period_wall_s
                    if status is not None and pose is not None:
                        self.progress(
                            f"[maze] t = {now:5.1f} s (wall {wall:4.0f} s): {status.state:11s}"
                            f" at ({pose[0]:+.2f}, {pose[1]:+.2f}) m, {status.bumps} bumps, "
                            f"{status.distance_m:.2f} m driven")
                ended_by = crossing_end(status.state if status is not None else None,
                                        status.elapsed_s if status is not None else 0.0,
                                        now, wall, s)
                if ended_by:
                    break
                time.sleep(0.1)
            time.sleep(0.5)  # the last grid / path / truth messages
            return self._result(t0, wall_start, ended_by)
        finally:
            self._stop_all()
            if hasattr(self, "_context"):
                self._context.try_shutdown()

    def _result(self, t0: float, wall_start: float, ended_by: str) -> CrossingResult:
        from ubot5_planner.occupancy_grid import BORDER, FREE, GOAL, SENSED, START

        maze = self.maze
        with self._lock:
            status, grid, path, potential = (self._status, self._grid, self._path,
                                             self._potential)
            map_to_odom = self._map_to_odom_m
            truth, odom = np.array(self._truth), np.array(self._odom)
            now = self._sim_time_s - t0
            contacts = list(self._contacts)
        labels = None
        if grid is not None:
            cells = np.array(grid.data, dtype=np.int16).reshape(grid.info.height, grid.info.width)
            labels = np.full(cells.shape, FREE, dtype=np.uint8)
            labels[cells == 100] = BORDER
            labels[cells == 70] = SENSED
            res, ox, oy = (grid.info.resolution, grid.info.origin.position.x,
                           grid.info.origin.position.y)
            for (x, y), label in ((maze.goal_m, GOAL), (maze.start_m, START)):
                labels[int((y - oy) // res), int((x - ox) // res)] = label
        final = tuple(truth[-1]) if len(truth) else (math.nan, math.nan)
        half = maze.pitch_m / 2
        state = status.state if status is not None else "no status"
        success = (state == "arrived" and abs(final[0] - maze.goal_m[0]) <= half
                   and abs(final[1] - maze.goal_m[1]) <= half)
        return CrossingResult(
            success=bool(success), state=state, message=status.message if status else "",
            time_s=now, bumps=status.bumps if status else 0,
            distance_m=status.distance_m if status else 0.0, truth_path=truth, odom_path=odom,
            labels=labels, final_path=None if path is None else path + np.asarray(map_to_odom),
            log10_phi=potential, final_truth_xy=final,
            goal_error_m=math.dist(final, maze.goal_m),
            wall_time_s=time.monotonic() - wall_start, ended_by=ended_by,
            logs={name: str(proc.log_path) for name, proc in self._procs.items()},
            contacts=contacts, map_to_odom_m=map_to_odom)


def crossing_figure(result: CrossingResult, maze, path: Path, title: str) -> Path:
    """Figure 5.3-like: the grid the planner published (start green, goal red, border black,
    sensed brown), its last streamline (blue), the true walls (grey) and the true and odometry
    paths (evaluation); beside it the published potential (log10 phi)."""
    from ubot5_planner.occupancy_grid import GridGeometry

    from ubot5_experiments.maze.pictures import _draw, _plt

    plt = _plt()
    n = result.labels.shape[0] if result.labels is not None else 75
    geometry = GridGeometry(maze.size_m, maze.size_m, maze.size_m / n, *maze.origin_m)
    labels = result.labels if result.labels is not None else np.zeros((n, n), dtype=np.uint8)
    fig, (ax, ax_phi) = plt.subplots(1, 2, figsize=(10.5, 5.2))
    _draw(ax, maze, geometry, labels, result.final_path,
          result.truth_path if len(result.truth_path) else None,
          result.odom_path if len(result.odom_path) else None)
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=7, framealpha=0.8)
    if result.log10_phi is not None:
        values = np.where(np.isfinite(result.log10_phi), result.log10_phi, np.nan)
        extent = (maze.origin_m[0], maze.origin_m[0] + maze.size_m, maze.origin_m[1],
                  maze.origin_m[1] + maze.size_m)
        image = ax_phi.imshow(values, origin="lower", extent=extent, cmap="viridis",
                              interpolation="nearest")
        fig.colorbar(image, ax=ax_phi, fraction=0.046, pad=0.04, label="log10 phi")
        if result.final_path is not None and len(result.final_path) > 1:
            ax_phi.plot(result.final_path[:, 0], result.final_path[:, 1], color="white", lw=1.2)
        ax_phi.set_aspect("equal")
        ax_phi.set_xticks([])
        ax_phi.set_yticks([])
    ax_phi.set_title("planner/potential at the end (log10 phi; obstacles blank)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
