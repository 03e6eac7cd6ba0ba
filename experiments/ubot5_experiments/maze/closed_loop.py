"""One maze crossed in-process: the simulator core in drive mode with the maze's walls, and
the robot's software cores stepped in lockstep with it.

The software sees only what the robot's would: encoders, measured motor currents and
odometry. Physics at 1 kHz (the simulator's lowest rate, to fit 20 mazes on two shared
cores), sensor samples at 500 Hz, the arm controllers at `control_rate_hz` (250 Hz). Per
control cycle: each arm's compliance controller (issue 5 core, compliant
mode, bumper posture) commands motor currents; the deflection of each compliant
end-effector, as the spring force K d, feeds the contact detector (ubot5_force core; the
"deflection" contacts of the compliance node); contact events go to the navigator with the
odometry pose. At `navigator_rate_hz` the navigator (planner inside) turns the odometry
pose into a body twist for the wheels. The truth (base pose, contact forces) is read only by
`TruthRecorder`, for scoring.

`balance=True` (`scripts/experiment maze --balance`): the simulator in balance mode and the
balance controller core (experiments' `BalancingRobot`: IMU and encoders in, wheel currents
out, 500 Hz) takes the navigator's twist instead of the drive-mode wheel servos; a fall ends
the trial (state "fallen").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ubot5_experiments.maze.scoring import horizontal_normal_error_deg

PHYSICS_RATE_HZ = 1000.0  # the simulator's lowest rate: 20+ mazes must fit on 2 cores
SAMPLE_RATE_HZ = 500.0
LEANING_END_S = 10.0  # balance mode: reported leaning on an obstacle this long ends a trial
END_EFFECTORS = ("left_end_effector", "right_end_effector")
# Contact forces are scored as in the compliance issue (5): the true end-effector/wall normal
# force at every physics step, unfiltered; its 10 ms average is reported beside it.
FORCE_WINDOW_SAMPLES = int(round(0.01 * PHYSICS_RATE_HZ))
# The maze's compliance settings over ComplianceConfig's defaults (TrialSettings.compliance
# overrides them): the yield bias leans the joints' rest friction compensation backward, so a
# wall met ahead breaks the arm free at once instead of meeting it held by the joints' static
# friction. With it (and TrialSettings.rearm_detector) 20 mazes peaked at 9.4 N mean instead
# of 14.5 N, 19 / 20 arrived as before (README, issue 6).
MAZE_COMPLIANCE: dict = {"yield_bias_n": 2.0}
# An end-effector's contact episode ends after this long without force [s]; episodes peaking
# below EPISODE_LOG_MIN_N are not logged (grazes).
EPISODE_GAP_S = 0.02
EPISODE_LOG_MIN_N = 3.0
# Balancing defaults over the maze's (README, "The missions while balancing"). A body held by
# a wall pitches onto it while the axle rolls back: only motion along the heading is progress
# for the navigator's stall rules and back-up distance. (The balancing base pushes a wall
# softly, which an arm held by joint static friction carries unsensed: MAZE_COMPLIANCE's
# yield bias and the re-arm matter there too.) It backs up straight: retracing the path
# driven turns in place where it turned, and a body that had leant on a wall end swung its
# rear corner into that wall end and leant on it (maze 17); straight, 19 / 20 arrived, 0 leaning
# (retracing: 18 / 20, README "The missions while balancing"). It steers by the bilinear
# gradient: with the smooth one 2 of 20 fell within 25 s, wedged turning in place at a wall
# (README issue 6, "Steering by a continuous gradient").
BALANCE_NAVIGATOR = {"progress_along_heading": True, "backup_turn_gain_per_s": 0.0,
                     "smooth_heading": False}


@dataclass
class TrialSettings:
    time_limit_s: float = 300.0
    navigator_rate_hz: float = 50.0
    control_rate_hz: float = 250.0  # compliance controllers and contact detection
    # with the arm sweep (`sweep`, off by default) 5 N (2 cm of the 250 N/m spring, as the
    # node graph's deflection contacts): the sweep's own lag (joint friction while the
    # equilibrium moves) reaches ~3 N
    contact_on_threshold_n: float = 2.0
    contact_off_threshold_n: float = 1.0
    contact_min_interval_s: float = 0.3
    # > 0: a sliding end-effector's contact normal is the force across its slide over this
    # window [s] (ubot5_force.sliding_contact; the compliance node's contact_sliding_window_s)
    contact_sliding_window_s: float = 0.0
    # Re-arm the contact detector each time the navigator drives on after a re-plan, from the
    # force each arm senses then (an arm held off its equilibrium by joint friction after a
    # bump, further with the yield bias, would otherwise stay "in contact" and hide the next
    # wall; ContactDetector.rearm)
    rearm_detector: bool = True
    settle_s: float = 1.5
    grid_cells: int = 75
    snapshot_period_s: float = 1.0
    balance: bool = False  # on two wheels, the balance controller tracking the twist
    navigator: dict = field(default_factory=dict)  # NavigatorConfig fields to change
    posture: dict = field(default_factory=dict)  # joint name -> [rad] over the bumper posture
    # ComplianceConfig fields to change over MAZE_COMPLIANCE ({"yield_bias_n": 0.0} with
    # rearm_detector False: the maze before the yield bias)
    compliance: dict = field(default_factory=dict)
    # ArmSweepConfig fields to change ({"period_s": 0.0}: no sweep); the sweep's equilibrium
    # moves at `sweep_equilibrium_speed_m_s` toward each new target
    sweep: dict = field(default_factory=dict)
    sweep_equilibrium_speed_m_s: float = 0.15
    # Correct the odometry by bumps on the grid's border (the planner's border_localizer, the
    # planner node's `border_localization`), its inner face the maze walls' half-thickness in
    border_localization: bool = False
    # A bump where the grid had one goes in with its footprint grown (the planner node's
    # `repeat_growth_m`, HarmonicPlanner); 0: off
    repeat_growth_m: float = 0.0


@dataclass
class TrialResult:
    seed: int
    success: bool
    state: str
    time_s: float
    driven_m: float
    shortest_m: float
    bumps: int
    body_collisions: int
    body_collision_links: list
    body_collision_episodes: list
    peak_contact_force_n: float  # true, per end-effector, every physics step, unfiltered [N]
    peak_contact_force_10ms_n: float  # the same averaged over 10 ms [N]
    peak_force_context: dict
    odometry_error_m: float
    solve_ms_median: float
    truth_path: np.ndarray
    odom_path: np.ndarray
    snapshots: list = field(default_factory=list)
    labels: np.ndarray | None = None
    known_labels: np.ndarray | None = None
    final_path: np.ndarray | None = None
    message: str = ""
    falls: int = 0
    touch_episodes: list = field(default_factory=list)  # end-effector contacts >= 3 N
    turn_stalls: int = 0  # turns in place that got nowhere (NavigatorConfig.turn_stall_s)
    side_touches: int = 0  # side guards begun (NavigatorConfig.side_touch_force_n)
    side_slides: int = 0  # side pushes read as a slide's friction (side_touch_slide_window_s)
    side_touch_log: list = field(default_factory=list)  # when, which arm, force [N], where
    bump_shrinks: int = 0  # no paths answered by shortening the bumps (HarmonicPlanner.plan)
    bump_growths: int = 0  # repeated bumps put in grown (HarmonicPlanner, repeat_growth_m)
    border_corrections: int = 0  # bumps on the border that moved the map-odom offset
    localized_error_m: float = math.nan  # |odometry + that offset - true| at the end [m]
    # each border correction: time [s], border, miss [m], and the true position error [m]
    # of the odometry and of the corrected pose then (scoring only)
    border_correction_log: list = field(default_factory=list)
    # each contact event's normal against the true contact normal then [deg] (scoring only)
    normal_errors_deg: list = field(default_factory=list)

    @property
    def path_ratio(self) -> float:
        return self.driven_m / self.shortest_m if self.shortest_m > 0 else math.nan


def bumper_posture() -> dict:
    from ament_index_python.packages import get_package_share_directory

    source = (Path(__file__).resolve().parents[3] / "ros2_ws" / "src" / "ubot5_force"
              / "config" / "bumper_posture.yaml")
    path = source if source.is_file() else (
        Path(get_package_share_directory("ubot5_force")) / "config" / "bumper_posture.yaml")
    data = yaml.safe_load(path.read_text())["bumper_posture"]
    return dict(zip(data["joint_names"], data["positions_rad"]))


def balancing_defaults(settings: TrialSettings) -> TrialSettings:
    """The settings with the balancing defaults under the fields not set explicitly."""
    from dataclasses import replace

    return replace(settings, navigator={**BALANCE_NAVIGATOR, **settings.navigator})


class TruthRecorder:
    """Evaluation only: the true base path, body collisions and end-effector contact forces.
    `sample()` after every physics step."""

    def __init__(self, sim):
        self._sim = sim
        self.path = [self._xy()]
        self.collision_links: dict[str, int] = {}
        self.peak_force_n = 0.0  # unfiltered, per end-effector
        self.peak_force_10ms_n = 0.0
        self.peak_context: dict = {}  # what the robot was doing at the unfiltered peak
        self._recent = {name: [0.0] * FORCE_WINDOW_SAMPLES for name in END_EFFECTORS}
        self._in_collision = False
        self.collision_events = 0
        self.episodes: list[dict] = []  # one per body-collision episode, for the analysis
        # one per end-effector contact episode peaking >= EPISODE_LOG_MIN_N (what made it)
        self.touch_episodes: list[dict] = []
        self._touch_open: dict[str, dict] = {}
        # the last force-weighted contact normal of each end-effector (world, into it), and
        # each contact event's angle from it [deg] (normal_error_deg)
        self._normal_world: dict[str, np.ndarray] = {}
        self.normal_errors_deg: list[float] = []
        self._steps = 0
        self.context = lambda: {}  # what the robot was doing (set by the trial loop)

    def _xy(self):
        position, _ = self._sim.world.base_pose()
        return float(position[0]), float(position[1])

    def sample(self) -> None:
        xy = self._xy()
        if math.hypot(xy[0] - self.path[-1][0], xy[1] - self.path[-1][1]) > 0.01:
            self.path.append(xy)
        body = False
        touch = dict.fromkeys(END_EFFECTORS, 0.0)
        normals = {}
        hits = []
        for link, position, normal, force in self._sim.world.contacts_with_robot():
            if link in END_EFFECTORS:
                touch[link] += float(force)
                normals[link] = normals.get(link, 0.0) + float(force) * np.asarray(normal)
            elif force > 0.0:
                body = True
                self.collision_links[link] = self.collision_links.get(link, 0) + 1
                hits.append((link, position, float(force)))
        self._steps += 1
        for name, force in touch.items():
            if force > 0.0:
                self._normal_world[name] = normals[name]
            self._touch_episode(name, force, normals.get(name))
            recent = self._recent[name]
            recent.append(force)
            del recent[0]
            if force > self.peak_force_n:
                self.peak_force_n = force
                self.peak_context = {"link": name, "force_n": round(force, 2),
                                     **self.context()}
            self.peak_force_10ms_n = max(self.peak_force_10ms_n, sum(recent) / len(recent))
        if body and not self._in_collision:
            self.collision_events += 1
            self.episodes.append(self._episode(xy, hits))
        elif body:
            episode = self.episodes[-1]
            episode["samples"] += 1
            episode["peak_force_n"] = max(episode["peak_force_n"], max(f for *_, f in hits))
            episode["links"] = sorted(set(episode["links"]) | {h[0] for h in hits})
        self._in_collision = body

    def _touch_episode(self, name: str, force: float, normal_world, final: bool = False
                       ) -> None:
        """Track one end-effector's contact episodes: at the onset and at the peak the
        navigator's state and speeds, the end-effector's approach speed along the contact
        normal (world, the walls stand still) and its speed relative to the base along it
        (the arm yielding: ~ the approach speed; stuck: ~0)."""
        now = self._steps / PHYSICS_RATE_HZ
        episode = self._touch_open.get(name)
        if episode is not None and force <= 0.0 and (
                final or now - episode["_last_s"] > EPISODE_GAP_S):
            del self._touch_open[name]
            episode["duration_s"] = round(episode.pop("_last_s") - episode.pop("_start_s"), 3)
            episode["impulse_n_s"] = round(episode["impulse_n_s"], 4)
            if episode["peak_force_n"] >= EPISODE_LOG_MIN_N:
                self.touch_episodes.append(episode)
            episode = None
        if force <= 0.0:
            return
        if episode is None:
            episode = {"link": name, "onset": self._kinematics(name, normal_world),
                       "peak_force_n": 0.0, "impulse_n_s": 0.0, "_start_s": now}
            self._touch_open[name] = episode
        episode["_last_s"] = now
        episode["impulse_n_s"] += force / PHYSICS_RATE_HZ
        if force > episode["peak_force_n"]:
            episode["peak_force_n"] = round(force, 2)
            episode["peak"] = self._kinematics(name, normal_world)
            episode["peak"]["after_onset_s"] = round(now - episode["_start_s"], 3)

    def score_normal(self, name: str, normal_base) -> None:
        """A contact event's normal (base frame, into the end-effector `name`) against the
        true one of that end-effector's last contact, in the horizontal plane: the angle
        [deg] goes to `normal_errors_deg` (none while it never touched)."""
        true = self._normal_world.get(name)
        if true is None:
            return
        error = horizontal_normal_error_deg(normal_base, self._sim.world.rotation_world_from_base(),
                                            true)
        if math.isfinite(error):
            self.normal_errors_deg.append(round(error, 2))

    def finish_touch_episodes(self) -> list[dict]:
        """The logged episodes, those still in contact at the end included."""
        for name in list(self._touch_open):
            self._touch_episode(name, 0.0, None, final=True)
        return self.touch_episodes

    def _kinematics(self, name: str, normal_world) -> dict:
        world = self._sim.world
        n = np.asarray(normal_world, dtype=float)
        n = n / max(np.linalg.norm(n), 1e-12)  # into the robot
        v_link = world.link_velocity(name)
        v_base, w_base = world.base_velocity()
        link, _ = world.link_pose(name)
        base, _ = world.base_pose()
        v_rel = v_link - v_base - np.cross(w_base, link - base)
        rot = world.rotation_world_from_base()
        return {**self.context(), "approach_m_s": round(float(-v_link @ n), 4),
                "yield_m_s": round(float(v_rel @ n), 4),
                "normal_base": [round(float(v), 2) for v in rot.T @ n]}

    def _episode(self, xy, hits) -> dict:
        """Where the body touched, in the robot's frame (x ahead, y left of base_link)."""
        yaw = self.yaw()
        c, s = math.cos(yaw), math.sin(yaw)
        local = []
        for _, position, _ in hits:
            dx, dy = position[0] - xy[0], position[1] - xy[1]
            local.append([round(c * dx + s * dy, 3), round(-s * dx + c * dy, 3),
                          round(float(position[2]), 3)])
        return {"links": sorted({h[0] for h in hits}), "at_robot_xyz_m": local[0],
                "world_xy_m": [round(float(hits[0][1][0]), 3), round(float(hits[0][1][1]), 3)],
                "robot_xy_m": [round(xy[0], 3), round(xy[1], 3)], "robot_yaw_rad": round(yaw, 3),
                "peak_force_n": max(f for *_, f in hits), "samples": 1, **self.context()}

    def yaw(self) -> float:
        _, q = self._sim.world.base_pose()
        x, y, z, w = q
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def run_trial(seed: int, settings: TrialSettings | None = None, progress=None) -> TrialResult:
    from ubot5_description.joint_torque_gains import load_configured_gains
    from ubot5_driver.arm_compliance import ArmComplianceController, ComplianceConfig
    from ubot5_force.contact_detector import ContactDetector
    from ubot5_force.sliding_contact import SlidingContactConfig
    from ubot5_planner.arm_sweep import ArmSweep, ArmSweepConfig
    from ubot5_planner.border_localizer import BorderLocalizer, BorderLocalizerConfig
    from ubot5_planner.navigator import Navigator, NavigatorConfig, PlannerGuide
    from ubot5_planner.occupancy_grid import GridGeometry
    from ubot5_planner.planner import HarmonicPlanner
    from ubot5_sim.maze_generator import generate_maze
    from ubot5_sim.simulator import SimConfig, Ubot5Simulator

    from ubot5_experiments.maze.scoring import shortest_path_m

    settings = settings or TrialSettings()
    if settings.balance:
        settings = balancing_defaults(settings)
    maze = generate_maze(seed)
    posture = {**bumper_posture(), **settings.posture}
    if settings.balance:
        from ubot5_experiments.balance_harness import BalancingRobot

        base = _BalancingBase(BalancingRobot(seed, physics_rate_hz=PHYSICS_RATE_HZ,
                                             initial_positions_rad=posture))
    else:
        base = _DriveBase(Ubot5Simulator(SimConfig(physics_rate_hz=PHYSICS_RATE_HZ,
                                                   mode="drive", seed=seed,
                                                   initial_positions_rad=posture)))
    sim = base.sim
    chunk = int(round(PHYSICS_RATE_HZ / SAMPLE_RATE_HZ))
    try:
        sim.spawn_walls(list(maze.segments), maze.thickness_m, maze.height_m)
        gains = load_configured_gains("").gains  # as the nodes: installed, else nominal
        compliance = ComplianceConfig(**{**MAZE_COMPLIANCE, **settings.compliance})
        arms = {arm: ArmComplianceController(arm, compliance, gains=gains)
                for arm in ("left", "right")}
        index = {name: i for i, name in enumerate(sim.joint_names)}
        arm_idx = {arm: [index[n] for n in ctl.joint_names] for arm, ctl in arms.items()}
        sim.command_positions(list(posture), list(posture.values()))
        base.settle(settings.settle_s)
        for ctl in arms.values():
            ctl.set_mode("compliant")
        sweep = None  # built at the first control cycle, from the equilibria at mode entry
        sweep_config = ArmSweepConfig(**settings.sweep)
        detector = ContactDetector(settings.contact_on_threshold_n,
                                   settings.contact_off_threshold_n,
                                   settings.contact_min_interval_s,
                                   sliding=SlidingContactConfig(
                                       window_s=settings.contact_sliding_window_s))
        # The operator's set-up (thesis 5.2): grid size and where the robot starts in it.
        size = maze.size_m
        geometry = GridGeometry(size, size, size / settings.grid_cells, maze.origin_m[0],
                                maze.origin_m[1])
        planner = HarmonicPlanner(geometry, repeat_growth_m=settings.repeat_growth_m)
        planner.set_goals([maze.goal_m])
        planner.set_start(*maze.start_m)
        config = NavigatorConfig(**settings.navigator)
        localizer = BorderLocalizer(geometry, BorderLocalizerConfig(
            enabled=settings.border_localization, border_inset_m=maze.thickness_m / 2))
        guide = PlannerGuide(planner, smooth_heading=bool(config.smooth_heading),
                             localizer=localizer)
        navigator = Navigator(guide, config)
        truth = TruthRecorder(sim)
        odometry = sim.odometry
        truth.context = lambda: {
            "time_s": round(sim.time_s - t0, 2), "state": navigator.state,
            "bumps": navigator.stats.bumps, "linear_m_s": round(navigator._linear.value, 3),
            "angular_rad_s": round(navigator._angular.value, 3),
            "sensed_n": {arm: round(float(np.linalg.norm(f)), 2)
                         for arm, f in sensed_vec.items()},
            "detector_on": [arm for arm in arms if detector.in_contact(arm)]}
        sensed_vec = {arm: np.zeros(3) for arm in arms}  # horizontal sensed spring force [N]

        def pose():
            p = odometry.pose
            return (p.x_m, p.y_m, p.yaw_rad)

        t0 = sim.time_s
        navigator.start(0.0, pose())
        nav_every = max(1, int(round(SAMPLE_RATE_HZ / settings.navigator_rate_hz)))
        control_every = max(1, int(round(SAMPLE_RATE_HZ / settings.control_rate_hz)))
        odom_path = [pose()[:2]]
        correction_log = []
        side_touch_log = []
        snapshots = []
        next_snapshot = 0.0
        k = 0
        while True:
            now = sim.time_s - t0
            q, qd = sim.joint_state()
            currents = sim.measured_currents_a()
            for arm, ctl in (arms.items() if k % control_every == 0 else ()):
                idx = arm_idx[arm]
                cmd = ctl.update(now, q[idx], qd[idx], currents[idx])
                if cmd.currents_a is not None:
                    sim.command_currents(cmd.joint_names, cmd.currents_a)
                else:
                    sim.command_positions(cmd.joint_names, cmd.positions_rad)
                sensed = -np.asarray(cmd.spring_force_n, dtype=float)
                sensed[2] = 0.0  # horizontal bumps only (the vertical spring carries the arm)
                sensed_vec[arm] = sensed
                event = detector.update(arm, now, sensed, cmd.endpoint_position_m)
                navigator.on_sensed_force(arm, now, sensed, cmd.endpoint_position_m)
                if navigator.stats.side_touches > len(side_touch_log):
                    side_touch_log.append({
                        "time_s": round(now, 2), "arm": arm,
                        "sensed_xy_n": [round(float(v), 2) for v in sensed[:2]],
                        "true_xy_m": [round(float(v), 3) for v in truth.path[-1]],
                        "true_yaw_rad": round(truth.yaw(), 3)})
                if event is not None:
                    truth.score_normal(f"{arm}_end_effector", event.contact_normal)
                    navigator.on_contact(event.contact_point_m, event.contact_normal, pose(),
                                         arm)
            if k % nav_every == 0:
                out = navigator.update(now, pose())
                if len(localizer.corrections) > len(correction_log):
                    correction_log += _correction_entries(
                        localizer.corrections[len(correction_log):], now, pose(),
                        guide.pose_in_map(pose()), truth.path[-1])
                base.command_twist(out.linear_m_s, out.angular_rad_s)
                if out.replanned and settings.rearm_detector:
                    for arm in arms:
                        detector.rearm(arm, sensed_vec[arm])
                if sweep is None and all(c.equilibrium_m is not None for c in arms.values()):
                    sweep = ArmSweep({arm: c.equilibrium_m for arm, c in arms.items()},
                                     sweep_config)
                if sweep is not None and sweep_config.enabled:
                    for arm, target in sweep.new_targets(now, out.exploring).items():
                        arms[arm].set_equilibrium_target(
                            target, settings.sweep_equilibrium_speed_m_s)
                if navigator.state in ("arrived", "no_path", "stopped", "error"):
                    break
                if now >= next_snapshot:
                    snapshots.append((now, guide.pose_in_map(pose()), planner.grid.labels.copy(),
                                      guide.path_map_m.copy(), truth.path[-1]))
                    next_snapshot = now + settings.snapshot_period_s
                if progress is not None and k % (nav_every * 250) == 0:
                    progress(now, navigator.state, navigator.stats.bumps)
            if now >= settings.time_limit_s:
                break
            if not base.step(chunk, truth.sample):
                break
            if k % nav_every == 0:
                odom_path.append(pose()[:2])
            k += 1
        true_xy = np.array(truth.path)
        final = true_xy[-1]
        goal_cell_half = maze.pitch_m / 2
        success = (navigator.state == "arrived" and abs(final[0] - maze.goal_m[0]) <= goal_cell_half
                   and abs(final[1] - maze.goal_m[1]) <= goal_cell_half)
        driven = float(np.sum(np.linalg.norm(np.diff(true_xy, axis=0), axis=1)))
        odo = np.array(pose()[:2])
        solves = guide.solve_times_s
        snapshots.append((sim.time_s - t0, guide.pose_in_map(pose()),
                          planner.grid.labels.copy(),
                          guide.path_map_m.copy(), truth.path[-1]))
        return TrialResult(
            seed=seed, success=bool(success) and not base.fallen,
            state=("fallen" if base.fallen else "leaning on a wall" if base.leaning
                   else navigator.state), falls=int(base.fallen),
            time_s=sim.time_s - t0, driven_m=driven, shortest_m=shortest_path_m(maze),
            bumps=navigator.stats.bumps, turn_stalls=navigator.stats.turn_stalls,
            side_touches=navigator.stats.side_touches, side_touch_log=side_touch_log,
            side_slides=navigator.stats.side_slides,
            bump_shrinks=planner.bump_shrinks,
            bump_growths=planner.bump_growths,
            border_corrections=len(localizer.corrections),
            border_correction_log=correction_log, normal_errors_deg=truth.normal_errors_deg,
            localized_error_m=float(np.linalg.norm(
                np.array(guide.pose_in_map(pose())[:2]) - final)),
            body_collisions=truth.collision_events,
            body_collision_links=sorted(truth.collision_links),
            body_collision_episodes=truth.episodes,
            touch_episodes=truth.finish_touch_episodes(),
            peak_contact_force_n=truth.peak_force_n,
            peak_contact_force_10ms_n=truth.peak_force_10ms_n,
            peak_force_context=truth.peak_context,
            odometry_error_m=float(np.linalg.norm(odo - final)),
            solve_ms_median=float(np.median(solves) * 1e3) if solves else math.nan,
            truth_path=true_xy, odom_path=np.array(odom_path), snapshots=snapshots,
            labels=planner.grid.labels.copy(), final_path=guide.path_map_m.copy(),
            message=navigator.message)
    finally:
        sim.close()


def _correction_entries(corrections, now_s, pose_odom, pose_map, true_xy) -> list[dict]:
    true_xy = np.asarray(true_xy, dtype=float)[:2]
    return [{"time_s": round(now_s, 2), "border": c.border, "miss_m": round(c.miss_m, 4),
             "odometry_error_m": round(float(np.linalg.norm(np.asarray(pose_odom[:2])
                                                            - true_xy)), 4),
             "corrected_error_m": round(float(np.linalg.norm(np.asarray(pose_map[:2])
                                                             - true_xy)), 4)}
            for c in corrections]


class _DriveBase:
    """Drive mode: the twist goes to the wheel velocity servos."""

    fallen = False
    leaning = False

    def __init__(self, sim):
        self.sim = sim

    def settle(self, seconds: float) -> None:
        self.sim.step(int(seconds / self.sim.dt_s))

    def command_twist(self, linear_m_s: float, angular_rad_s: float) -> None:
        self.sim.command_base_velocity(linear_m_s, angular_rad_s)

    def step(self, physics_steps: int, each_physics_step) -> bool:
        for _ in range(physics_steps):
            self.sim.step(1)
            each_physics_step()
        return True


class _BalancingBase:
    """Balance mode: the balance controller tracks the twist; one sample = one control
    period. False from `step` once the robot fell (declared by the controller or true) or
    has leant on an obstacle for `LEANING_END_S` (the controller's report: it cannot get up
    by itself, so the trial ends there instead of at the time limit)."""

    def __init__(self, robot):
        self.robot = robot
        self.sim = robot.sim
        self.fallen = False
        self.leaning = False
        self._leaning_periods = 0

    def settle(self, seconds: float) -> None:
        self.fallen = not self.robot.run(seconds)

    def command_twist(self, linear_m_s: float, angular_rad_s: float) -> None:
        self.robot.controller.command_twist(linear_m_s, angular_rad_s)

    def step(self, physics_steps: int, each_physics_step) -> bool:
        out = self.robot.period(each_physics_step)
        self.fallen = self.fallen or out.fallen or self.robot.truly_fallen()
        self._leaning_periods = self._leaning_periods + 1 if out.leaning else 0
        self.leaning = self._leaning_periods * self.robot.controller.dt_s >= LEANING_END_S
        return not (self.fallen or self.leaning)
