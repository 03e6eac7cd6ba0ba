"""`scripts/experiment balance`: the balance controller on simulated robots (issue 8).

Per trial (robot seed = --seed + trial), each part on a fresh robot in the simulator's balance
mode, in process (`balance_harness`: simulator core at 2 kHz, controller core at 500 Hz):
  course      stand 2 s, drive a straight 5 m course at 0.5 m/s (cmd_vel), stop, stand 3 s;
              pitch RMS about the posture's equilibrium while driving, speed tracking.
  pushes      0.2 s horizontal pushes at the right end-effector, forward and backward, on a
              ladder of magnitudes (5 N steps) until one is not recovered (a fall, or not back
              within 3 deg of the equilibrium 3 s later); the largest recovered with all smaller
              ones recovered, per direction.
  arm motion  the arms swept through reaching, overhead, sideways and trunk-turned postures
              (1 rad/s ramps) standing, then again while driving at 0.3 m/s, then holding a
              1.88 kg load (9.2 N down at each hand, taken up over 1.5 s) for 5 s with both
              arms reaching forward; the balance controller's observed load moment (its
              change from before the load, the last 3 s of the hold) against the true one.
  wall push   arms reaching forward, drive into a wall at 0.2 m/s, keep pushing, back off.
Metrics: falls (course), pitch_rms_deg (mean over trials; _max the worst), max_push_n (the
smallest over trials and directions), arm_motion_falls, push_falls_at_or_below_20_n, and
tracking figures. Targets: 0 falls; 20 N pushes recovered.
"""

from __future__ import annotations

import math
import multiprocessing
import statistics
from pathlib import Path

import numpy as np

from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress

NAME = "balance"
DESCRIPTION = "balance controller: falls, pitch RMS on a 5 m course, largest push recovered"
COURSE_M = 5.0
COURSE_SPEED_M_S = 0.5
PUSH_DURATION_S = 0.2
PUSH_SETTLE_S = 3.0
PUSH_RECOVERED_DEG = 3.0
TARGET_PUSH_N = 20.0
LOAD_N = 1.88 * 9.81 / 2  # the standard bucket shared by both hands
LOAD_RAMP_S = 1.5

ARM_SEQUENCE = [  # (joint targets [rad], hold [s]) swept at 1 rad/s
    ({"left_arm_tilt_joint": 1.5, "right_arm_tilt_joint": 1.5,
      "left_arm_elbow_joint": -1.5, "right_arm_elbow_joint": -1.5}, 1.0),
    ({"right_arm_tilt_joint": 2.8, "left_arm_tilt_joint": -0.5}, 1.0),
    ({"left_arm_pan_joint": 1.2, "right_arm_pan_joint": 1.2, "right_arm_tilt_joint": 1.0}, 1.0),
    ({"trunk_joint": 0.8, "left_arm_pan_joint": 0.0, "right_arm_pan_joint": 0.0,
      "left_arm_tilt_joint": 1.5, "right_arm_tilt_joint": 1.5}, 1.0),
    ({"trunk_joint": 0.0, "left_arm_tilt_joint": 0.0, "right_arm_tilt_joint": 0.0,
      "left_arm_elbow_joint": 0.0, "right_arm_elbow_joint": 0.0}, 1.0),
]
ARM_SPEED_RAD_S = 1.0


def _robot(seed: int):
    from ubot5_experiments.balance_harness import BalancingRobot

    return BalancingRobot(seed)


def _lean_deg(robot) -> float:
    return math.degrees(robot.true_pitch_rad() - robot.true_equilibrium_pitch_rad())


def run_course(seed: int, quick: bool) -> dict:
    robot = _robot(seed)
    trace = []
    try:
        def record(r):
            if r.periods % 5 == 0:
                trace.append((r.time_s, _lean_deg(r), r.last.speed_m_s, r.base_position_m()[0]))

        standing = robot.run(2.0, each=record)
        start_x = robot.base_position_m()[0]
        start_t = robot.time_s
        leans, speeds, fell = [], [], not standing
        course = COURSE_M / (2.5 if quick else 1.0)
        while not fell and robot.base_position_m()[0] - start_x < course:
            fell = not robot.run(0.02, twist=(COURSE_SPEED_M_S, 0.0), each=record)
            leans.append(_lean_deg(robot))
            speeds.append(float(np.linalg.norm(robot.sim.world.base_velocity()[0][:2])))
            if robot.time_s - start_t > 3 * course / COURSE_SPEED_M_S:
                break  # not getting there
        course_time = robot.time_s - start_t
        travelled = robot.base_position_m()[0] - start_x
        if not fell:
            fell = not robot.run(3.0, each=record)
        cruise = speeds[len(speeds) // 3:] or [0.0]
        return {"fell": fell, "pitch_rms_deg": float(np.sqrt(np.mean(np.square(leans))))
                if leans else math.nan, "pitch_max_deg": float(np.max(np.abs(leans)))
                if leans else math.nan, "course_time_s": course_time, "travelled_m": travelled,
                "cruise_speed_m_s": float(np.mean(cruise)),
                "lateral_drift_m": float(robot.base_position_m()[1]), "trace": trace}
    finally:
        robot.close()


def run_pushes(seed: int, direction: float, magnitudes: list[float]) -> dict:
    robot = _robot(seed)
    recovered, results, trace = 0.0, [], []
    try:
        def record(r):
            if r.periods % 5 == 0:
                trace.append((r.time_s, _lean_deg(r), r.base_position_m()[0]))

        if not robot.run(2.0, each=record):
            return {"max_recovered_n": 0.0, "results": [(0.0, False)], "trace": trace}
        for force in magnitudes:
            robot.sim.apply_endpoint_force("right", [direction * force, 0.0, 0.0],
                                           frame="world", duration_s=PUSH_DURATION_S)
            up = robot.run(PUSH_DURATION_S + PUSH_SETTLE_S, each=record)
            ok = up and abs(_lean_deg(robot)) < PUSH_RECOVERED_DEG
            results.append((force, ok))
            if not ok:
                break
            recovered = force
        return {"max_recovered_n": recovered, "results": results, "trace": trace}
    finally:
        robot.close()


def _ramp_arms(robot, targets: dict[str, float], hold_s: float, twist) -> bool:
    q, _ = robot.sim.joint_state()
    start = {n: float(q[robot.sim.joint_names.index(n)]) for n in targets}
    duration = max(abs(targets[n] - start[n]) for n in targets) / ARM_SPEED_RAD_S
    steps = max(1, round(duration / 0.02))
    for k in range(1, steps + 1):
        s = k / steps
        robot.command_arms({n: start[n] + s * (targets[n] - start[n]) for n in targets})
        if not robot.run(0.02, twist=twist):
            return False
    return robot.run(hold_s, twist=twist)


def _load_moment_truth_nm(robot, force_down_n: float) -> float:
    """Moment about the axle [N m] (positive pitching forward) of `force_down_n` [N] hung at
    each end-effector centre (truth, for scoring the controller's load observer)."""
    base = robot.base_position_m()
    yaw = robot.base_yaw_rad()
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    return sum(force_down_n * float(heading @ (robot.sim.world.link_pose(
        f"{arm}_end_effector")[0][:2] - base[:2])) for arm in ("left", "right"))


def _hold_load(robot) -> tuple[bool, tuple[float, float] | None]:
    """The 1.88 kg load taken up over LOAD_RAMP_S (as a grasp would lift it) and held 5 s;
    (up, (observed, true) moment of it about the axle [N m]): the controller's load observer
    over the last 3 s, its change from the 0.5 s before the load, and the truth."""
    before, held = [], []
    if not robot.run(0.5, each=lambda r: before.append(r.last.load_moment_nm)):
        return False, None
    steps = round(LOAD_RAMP_S / 0.02)
    up = True
    for k in range(1, steps + 1):
        for arm in ("left", "right"):
            robot.sim.apply_endpoint_force(arm, [0.0, 0.0, -LOAD_N * k / steps], frame="world")
        up = up and robot.run(0.02)
    up = up and robot.run(2.0) and robot.run(3.0, each=lambda r: held.append(
        (r.last.load_moment_nm, _load_moment_truth_nm(r, LOAD_N))))
    for arm in ("left", "right"):
        robot.sim.clear_endpoint_force(arm)
    if not up:
        return False, None
    observed, true = np.array(held).T
    return True, (float(np.mean(observed) - np.mean(before)), float(np.mean(true)))


def run_arm_motion(seed: int, quick: bool) -> dict:
    outcome = {}
    for case, twist, load in (("standing", None, False), ("driving", (0.3, 0.0), False),
                              ("load", None, True)):
        if quick and case == "driving":
            continue
        robot = _robot(seed)
        try:
            up = robot.run(2.0)
            if load:  # reach forward, take the load, hold it 5 s, let go, arms back
                up = up and _ramp_arms(robot, ARM_SEQUENCE[0][0], 1.0, None)
                moments = None
                if up:
                    up, moments = _hold_load(robot)
                up = up and _ramp_arms(robot, ARM_SEQUENCE[-1][0], 2.0, None)
            for targets, hold in ([] if load else ARM_SEQUENCE):
                if not up:
                    break
                up = _ramp_arms(robot, targets, hold, twist)
            outcome[case] = {"fell": not up, "max_lean_deg": abs(_lean_deg(robot)),
                             "sim_time_s": robot.time_s}
            if moments is not None:
                outcome[case]["observed_moment_nm"], outcome[case]["true_moment_nm"] = moments
        finally:
            robot.close()
    return outcome


def run_wall_push(seed: int) -> dict:
    """Arms reaching forward, drive into a wall at 0.2 m/s, keep pushing 4 s, back off."""
    from ubot5_sim.pybullet_world import WallSegment

    robot = _robot(seed)
    peak_force, peak_lean = 0.0, 0.0
    try:
        up = robot.run(1.0) and _ramp_arms(robot, ARM_SEQUENCE[0][0], 0.5, None)
        reach = robot.sim.world.link_pose("right_end_effector")[0][0]
        robot.sim.spawn_walls([WallSegment(reach + 0.5, -1.0, reach + 0.5, 1.0)])
        for k in range(round(9.0 / 0.02)):
            if not up:
                break
            up = robot.run(0.02, twist=(0.2, 0.0) if k < 350 else (-0.2, 0.0))
            contacts = robot.sim.world.contacts_with_robot()
            peak_force = max(peak_force, sum(f for *_, f in contacts))
            peak_lean = max(peak_lean, abs(_lean_deg(robot)))
        return {"fell": not up, "peak_contact_force_n": peak_force, "max_lean_deg": peak_lean}
    finally:
        robot.close()


def run_trial(args) -> dict:
    seed, quick = args
    magnitudes = ([10.0, 20.0] if quick else [5.0 * k for k in range(1, 13)])
    return {"seed": seed, "course": run_course(seed, quick),
            "push_forward": run_pushes(seed, 1.0, magnitudes),
            "push_backward": run_pushes(seed, -1.0, magnitudes),
            "arm_motion": run_arm_motion(seed, quick),
            "wall_push": run_wall_push(seed)}


def _plot(trials: list[dict], plots: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    first = trials[0]
    t, lean, speed, x = (np.array(v) for v in zip(*first["course"]["trace"]))
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    axes[0].plot(t, lean)
    axes[0].set_ylabel("pitch - equilibrium [deg]")
    axes[1].plot(t, speed)
    axes[1].axhline(COURSE_SPEED_M_S, color="grey", ls="--")
    axes[1].set_ylabel("axle speed (encoders) [m/s]")
    axes[2].plot(t, x)
    axes[2].set_ylabel("true x [m]")
    axes[2].set_xlabel("simulated time [s]")
    fig.suptitle(f"5 m course at {COURSE_SPEED_M_S} m/s, robot seed {first['seed']}")
    fig.tight_layout()
    path = plots / "balance_course.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    out.append(path)
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for key, label in (("push_forward", "forward"), ("push_backward", "backward")):
        t, lean, x = (np.array(v) for v in zip(*first[key]["trace"]))
        axes[0].plot(t, lean, label=label)
        axes[1].plot(t, x, label=label)
    axes[0].set_ylabel("pitch - equilibrium [deg]")
    axes[1].set_ylabel("true x [m]")
    axes[1].set_xlabel("simulated time [s] (a push every 3.2 s, 5 N more each)")
    axes[0].legend()
    fig.suptitle(f"0.2 s pushes at the right end-effector, robot seed {first['seed']}")
    fig.tight_layout()
    path = plots / "balance_pushes.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    out.append(path)
    return out


def _load_observer_errors(trials: list[dict]) -> list[float]:
    """Per trial that held the load: the balance controller's observed moment of it (its
    change from before the load) minus the true one [N m]."""
    cases = [t["arm_motion"].get("load", {}) for t in trials]
    return [c["observed_moment_nm"] - c["true_moment_nm"] for c in cases
            if "observed_moment_nm" in c]


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    plots = Path(options.plots_dir or Path("results") / NAME)
    plots.mkdir(parents=True, exist_ok=True)
    trials_n = options.trials or (1 if options.quick else 3)
    jobs = [(options.seed + k, options.quick) for k in range(trials_n)]
    trials = []
    if options.jobs > 1:
        with multiprocessing.get_context("spawn").Pool(min(options.jobs, trials_n)) as pool:
            for k, trial in enumerate(pool.imap(run_trial, jobs)):
                trials.append(trial)
                progress.update("trials", k + 1, trials_n, f"seed {trial['seed']}")
    else:
        for k, job in enumerate(jobs):
            progress.update("trials", k, trials_n, f"seed {job[0]} running")
            trials.append(run_trial(job))
            progress.update("trials", k + 1, trials_n, f"seed {job[0]} done")

    courses = [t["course"] for t in trials]
    pushes = [t[k]["max_recovered_n"] for t in trials for k in ("push_forward", "push_backward")]
    small_push_falls = sum(1 for t in trials for k in ("push_forward", "push_backward")
                           for force, ok in t[k]["results"] if force <= TARGET_PUSH_N and not ok)
    arm_cases = [c for t in trials for c in t["arm_motion"].values()]
    metrics = {
        "trials": trials_n,
        "seeds": [t["seed"] for t in trials],
        "falls": sum(c["fell"] for c in courses),
        "pitch_rms_deg": statistics.mean(c["pitch_rms_deg"] for c in courses),
        "pitch_rms_deg_max": max(c["pitch_rms_deg"] for c in courses),
        "pitch_max_deg": max(c["pitch_max_deg"] for c in courses),
        "course_m": COURSE_M / (2.5 if options.quick else 1.0),
        "course_speed_m_s": COURSE_SPEED_M_S,
        "cruise_speed_m_s": statistics.mean(c["cruise_speed_m_s"] for c in courses),
        "course_time_s": statistics.mean(c["course_time_s"] for c in courses),
        "max_push_n": min(pushes),
        "max_push_n_per_trial_and_direction": pushes,
        "push_duration_s": PUSH_DURATION_S,
        "push_falls_at_or_below_20_n": small_push_falls,
        "arm_motion_falls": sum(c["fell"] for c in arm_cases),
        "arm_motion_runs": len(arm_cases),
        "load_observer_moment_error_nm": _load_observer_errors(trials),
        "wall_push_falls": sum(t["wall_push"]["fell"] for t in trials),
        "wall_push_peak_contact_force_n": max(t["wall_push"]["peak_contact_force_n"]
                                              for t in trials),
        "targets": {"falls": 0, "max_push_n": TARGET_PUSH_N},
    }
    rows = [("falls on the course (5 m at 0.5 m/s, stand, stop)", metrics["falls"], "0"),
            ("pitch_rms_deg (mean / worst trial)",
             f"{metrics['pitch_rms_deg']:.2f} / {metrics['pitch_rms_deg_max']:.2f}", "-"),
            ("peak |pitch - equilibrium| on the course [deg]", metrics["pitch_max_deg"], "-"),
            ("cruise speed [m/s]", metrics["cruise_speed_m_s"], "0.5"),
            ("max_push_n (0.2 s at an end-effector, worst case)", metrics["max_push_n"],
             ">= 20"),
            ("falls from pushes <= 20 N", small_push_falls, "0"),
            ("arm_motion_falls", f"{metrics['arm_motion_falls']} of {len(arm_cases)}", "0"),
            ("load observer: moment of the 1.88 kg load, observed - true [N m] per trial",
             ", ".join(f"{e:+.2f}" for e in metrics["load_observer_moment_error_nm"]), "-"),
            ("falls pushing a wall (arms forward, 0.2 m/s, 7 s)",
             f"{metrics['wall_push_falls']} of {trials_n}", "0")]
    for t in trials:
        c = t["course"]
        rows.append((f"seed {t['seed']}: course pitch RMS / peak [deg], pushes fwd / back [N]",
                     f"{c['pitch_rms_deg']:.2f} / {c['pitch_max_deg']:.2f}, "
                     f"{t['push_forward']['max_recovered_n']:.0f} / "
                     f"{t['push_backward']['max_recovered_n']:.0f}", "-"))
    artifacts = _plot(trials, plots)
    return ExperimentResult(metrics=metrics, table_header=("metric", "value", "target"),
                            table_rows=rows, artifacts=artifacts + [plots])
