"""Bimanual grasping by probing (thesis chapter 6), in-process: `scripts/experiment grasp`.

Each trial puts a free-standing bucket (diameter 0.15-0.30 m, mass 0.5-2.0 kg, friction
0.5-1.0, its centre up to 3 cm from where the goal says it is) on a pedestal in front of the
robot in the stand, and runs the `grasp` node's state machine (ubot5_grasp) on the
compliance controller cores (ubot5_driver) and the force estimator core (ubot5_force); the
software sees encoders and measured motor currents only. The simulator's truth scores it
(grasp_scoring). `--seed N`: the robot (its hardware errors) and the trials' draws.

`--balance` (issue 8, `grasp_balance_harness`): the standard bucket (0.2032 m, 1.88 kg,
friction 0.8) with the drawn offsets, grasped by the robot balancing on its wheels; target
success >= 80 %; adds the base's drift (truth, horizontal, from where the grasp started)
while probing and overall, falls, and whether the robot leant on the bucket's pedestal (a
robot propped up by the pedestal is not balancing: no success). `--load-model
given|payload|feedforward|off`: how the held load enters the balance controller (default
given: the standard bucket's mass, ramped in from the lift's start, a point mass at the
hands; payload: the springs' estimate of it; see `grasp_balance_harness`);
`--carry-tolerance-m` (0.1): the LQR's position tolerance from the squeeze on;
`--hold-yaw-tolerance-rad` (0.02; 0: the driving tuning's 0.2): its yaw tolerance while the
robot holds its place to probe; `--lift-speed-tolerance-m-s` (0.02; 0: the carry tuning's
0.3): its speed tolerance in the lift and the hold.
`--clearance-m`: where the balancing robot stands, its torso's front to the pedestal with the
bucket where the goal says (default 0.08 m; the stand's geometry leaves 0.03 m), and it grasps
from there; `--placement` makes it place itself first (`--target-ahead-m`: where the object's
centre should end up, level, ahead of the axle; see `grasp_placement`; off by default: it
measured more falls and pedestal contacts than none, see the README). Pass
`--json results/grasp_balance.json --plots results/grasp_balance` to keep the stand-mode
results.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import multiprocessing
from pathlib import Path

import numpy as np

from ubot5_experiments.framework import (
    ExperimentOptions,
    ExperimentResult,
    Progress,
    finite_median,
    numeric_overrides,
)

NAME = "grasp"
DESCRIPTION = "grasp by probing: free-standing buckets, success, probes, epsilon, displacement"
DEFAULT_TRIALS = 20
QUICK_TRIALS = 2
TARGETS = {"success_rate": 0.95, "median_probes": 6, "median_object_displacement_m": 0.02,
           "median_normal_error_deg": 10.0}
DIAMETER_M = (0.15, 0.30)
MASS_KG = (0.5, 2.0)
FRICTION = (0.5, 1.0)
MAX_OFFSET_M = 0.03
CURRENT_LIMIT_FRACTION = 2.0


BALANCE_TARGETS = {"success_rate": 0.80}
STANDARD_BUCKET = {"diameter_m": 0.2032, "mass_kg": 1.88, "friction": 0.8}


@dataclasses.dataclass(frozen=True)
class _Task:
    seed: int
    index: int
    spec: object
    gains_path: str | None
    balance: bool = False
    load_model: str = "payload"
    pedestal_clearance_m: float | None = None
    placement: bool = False
    target_ahead_m: float | None = None
    carry_tolerance_m: float | None = None
    null_hold_nm_per_rad: float = 0.0
    lift_speed_tolerance_m_s: float | None = None
    hold_yaw_tolerance_rad: float | None = None
    grasp_settings: tuple = ()  # (field, value) pairs replacing balance_settings()'s


def _extra_args(extra):
    from ubot5_experiments.grasp_balance_harness import (
        BALANCE_RESIDUAL_THRESHOLD,
        HOLD_YAW_TOLERANCE_RAD,
        LIFT_SPEED_TOLERANCE_M_S,
        LOAD_MODELS,
        NULL_SPACE_HOLD_NM_PER_RAD,
    )

    parser = argparse.ArgumentParser(prog="scripts/experiment grasp", add_help=False)
    parser.add_argument("--balance", action="store_true")
    parser.add_argument("--load-model", choices=LOAD_MODELS,
                        default="given",
                        help="balancing: the held load in the balance model: the springs' "
                             "payload estimate, the bucket's given mass, the balance "
                             "controller's observed moment (capped at the given mass), a lean "
                             "feed-forward, or none")
    parser.add_argument("--carry-tolerance-m", type=float, default=0.1,
                        help="balancing: LQR position tolerance from the squeeze on [m] "
                             "(the driving tuning's: 0.3)")
    parser.add_argument("--lift-speed-tolerance-m-s", type=float,
                        default=LIFT_SPEED_TOLERANCE_M_S,
                        help="balancing: LQR speed tolerance in the lift and the hold [m/s] "
                             "(0: the carry tuning's 0.3 there too)")
    parser.add_argument("--hold-yaw-tolerance-rad", type=float, default=HOLD_YAW_TOLERANCE_RAD,
                        help="balancing: LQR yaw tolerance while the robot holds its place to "
                             "probe [rad] (0: the driving tuning's 0.2)")
    parser.add_argument("--null-hold-nm-per-rad", type=float, default=NULL_SPACE_HOLD_NM_PER_RAD,
                        help="balancing: from the squeeze on, each arm's null space (the "
                             "elbow's swing) held by a joint spring of this stiffness toward "
                             "the posture at the last phase change [N m/rad] (0: left to "
                             "friction)")
    parser.add_argument("--residual-threshold", type=float,
                        default=BALANCE_RESIDUAL_THRESHOLD,
                        help="balancing: squeeze when the probes' wrench residual epsilon "
                             "falls below this (the stand's: 0.006)")
    parser.add_argument("--grasp-setting", action="append", default=[], metavar="FIELD=VALUE",
                        help="balancing: a numeric GraspSettings field to change (repeatable; "
                             "for A/B runs, e.g. squeeze_force_n=24)")
    parser.add_argument("--clearance-m", type=float, default=None,
                        help="balancing: torso front to pedestal [m] with the bucket where "
                             "the goal says (default grasp_balance_harness."
                             "PEDESTAL_CLEARANCE_M; the stand's geometry: 0.03)")
    parser.add_argument("--placement", action="store_true",
                        help="balancing: place itself from a first probe before the grasp "
                             "(default: grasp from where the robot stands)")
    parser.add_argument("--trial-ids", default="",
                        help="balancing: run only these trials of the --trials drawn, e.g. "
                             "2,5,8 (same draws and robot; for A/B runs on chosen trials)")
    parser.add_argument("--target-ahead-m", type=float, default=None,
                        help="balancing: self-placement target, the object's centre this far "
                             "ahead of the axle, level [m] (default ubot5_grasp.self_placement."
                             "PlacementSettings)")
    args, unknown = parser.parse_known_args(list(extra))
    if unknown:
        raise SystemExit(f"grasp: unknown options {unknown}")
    for option in ("lift_speed_tolerance_m_s", "hold_yaw_tolerance_rad"):
        value = getattr(args, option)
        if not (math.isfinite(value) and value >= 0.0):
            raise SystemExit(f"grasp: --{option.replace('_', '-')} must be >= 0 (0: off), got "
                             f"{value!r}")
    try:
        args.trial_ids = sorted({int(k) for k in args.trial_ids.split(",") if k.strip()})
    except ValueError:
        raise SystemExit(f"grasp: --trial-ids takes indices like 2,5,8, got "
                         f"{args.trial_ids!r}") from None
    if any(k < 0 for k in args.trial_ids):
        raise SystemExit("grasp: --trial-ids takes indices >= 0")
    try:
        args.grasp_setting = {"residual_threshold": args.residual_threshold,
                              **_grasp_overrides(args.grasp_setting)}
    except ValueError as exc:
        raise SystemExit(f"grasp: {exc}") from exc
    return args


def _grasp_overrides(items) -> dict:
    """FIELD=VALUE strings for GraspSettings' numeric fields."""
    from ubot5_grasp.grasp_settings import GraspSettings

    kinds = {f.name: type(f.default) for f in dataclasses.fields(GraspSettings)
             if type(f.default) in (int, float)}
    out = {}
    for name, value in numeric_overrides(items).items():
        if name not in kinds or isinstance(value, tuple):
            raise ValueError(f"--grasp-setting takes one of {sorted(kinds)} with one value, "
                             f"got {name!r}")
        out[name] = kinds[name](value)
    return out


def draw_buckets(seed: int, trials: int) -> list:
    from ubot5_experiments.grasp_harness import BucketSpec

    rng = np.random.default_rng(seed + 7_000_001)
    specs = []
    for _ in range(trials):
        radius, angle = MAX_OFFSET_M * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        specs.append(BucketSpec(diameter_m=float(rng.uniform(*DIAMETER_M)),
                                mass_kg=float(rng.uniform(*MASS_KG)),
                                friction=float(rng.uniform(*FRICTION)),
                                offset_xy_m=(radius * math.cos(angle), radius * math.sin(angle))))
    return specs


def compliance_config():
    """The compliance controller's settings as its node runs them (the node's YAML file),
    with currents up to twice the continuous rating while the thermal model allows it
    (`current_limit_fraction: 2.0`, which the demo passes to the node too): the pan and twist
    motors cannot squeeze more than ~7 N at their 1.4 A rating."""
    import yaml
    from ament_index_python.packages import get_package_share_directory
    from ubot5_driver.arm_compliance import ComplianceConfig
    from ubot5_driver.virtual_spring import SpringGains

    path = (Path(get_package_share_directory("ubot5_driver")) / "config"
            / "compliance_controller_node.yaml")
    p = yaml.safe_load(path.read_text())["compliance_controller_node"]["ros__parameters"]
    springs = SpringGains(**{k: p[k] for k in (
        "radial_stiffness_n_per_m", "vertical_stiffness_up_n_per_m",
        "vertical_stiffness_down_n_per_m", "horizontal_damping_n_s_per_m",
        "vertical_damping_n_s_per_m", "max_force_n")})
    keys = ("gravity_source", "equilibrium_speed_m_s", "endpoint_speed_m_s",
            "endpoint_time_constant_s", "null_space_gain_per_s", "target_tolerance_m",
            "blend_s", "watchdog_timeout_s", "friction_compensation_fraction",
            "coulomb_compensation_fraction", "end_effector_radius_m")
    return ComplianceConfig(springs=springs, **{k: p[k] for k in keys},
                            hold_stiffness_a_per_rad=tuple(p["hold_stiffness_a_per_rad"]),
                            current_limit_fraction=CURRENT_LIMIT_FRACTION)


def grasp_settings():
    """The grasp machine's settings as the `grasp` node runs them (its YAML file)."""
    import yaml
    from ament_index_python.packages import get_package_share_directory
    from ubot5_grasp.grasp_settings import GraspSettings

    path = Path(get_package_share_directory("ubot5_grasp")) / "config" / "grasp.yaml"
    p = yaml.safe_load(path.read_text())["grasp"]["ros__parameters"]
    values = {f.name: p[f.name] for f in dataclasses.fields(GraspSettings) if f.name in p}
    values["default_center_m"] = tuple(values.get("default_center_m",
                                                  GraspSettings().default_center_m))
    return GraspSettings(**values)


def _gains(path: str | None):
    if path is None:
        return None, None
    from ubot5_description.joint_torque_gains import load_gains
    from ubot5_force.force_estimator import load_joint_gains

    return load_gains(path), load_joint_gains(path)


def _run_task(task: _Task):
    from ubot5_experiments.grasp_harness import run_trial

    gains, estimator_gains = _gains(task.gains_path)
    if task.balance:
        from ubot5_grasp.self_placement import PlacementSettings

        from ubot5_experiments.grasp_balance_harness import (
            PEDESTAL_CLEARANCE_M,
            balance_settings,
            run_balancing_trial,
        )

        clearance = (PEDESTAL_CLEARANCE_M if task.pedestal_clearance_m is None
                     else task.pedestal_clearance_m)
        placement = None
        if task.placement:
            placement = (PlacementSettings() if task.target_ahead_m is None
                         else PlacementSettings(target_ahead_m=task.target_ahead_m))
        settings = dataclasses.replace(balance_settings(), **dict(task.grasp_settings))
        return task.index, run_balancing_trial(task.seed, task.spec, settings,
                                               compliance_config(),
                                               gains, estimator_gains,
                                               load_model=task.load_model,
                                               given_mass_kg=STANDARD_BUCKET["mass_kg"],
                                               carry_position_tolerance_m=task.carry_tolerance_m,
                                               null_space_hold_nm_per_rad=task.null_hold_nm_per_rad,
                                               lift_speed_tolerance_m_s=task.lift_speed_tolerance_m_s,
                                               hold_yaw_tolerance_rad=task.hold_yaw_tolerance_rad,
                                               pedestal_clearance_m=clearance,
                                               placement=placement)
    log = run_trial(task.seed, task.spec, grasp_settings(), compliance_config(), gains,
                    estimator_gains)
    return task.index, log


def _gains_path(options: ExperimentOptions, progress: Progress) -> str | None:
    """The robot's calibrated joint torque gains: the installed file for seed 0 (it was
    produced for that robot), else a calibration run through the robot's own interfaces
    (cached in the plots directory)."""
    from ubot5_description.joint_torque_gains import default_gains_path

    if options.seed == 0:
        path = default_gains_path()
        return None if path is None else str(path)
    cached = options.plots_dir / f"joint_torque_gains_seed{options.seed}.yaml"
    if cached.is_file():
        return str(cached)
    from ubot5_experiments import calibrate_gains
    from ubot5_experiments.framework import ExperimentOptions as Options

    progress.log(f"calibrating the joint torque gains of robot seed {options.seed} "
                 "(once; cached)")
    calibrate_gains.run(Options(seed=options.seed, plots_dir=options.plots_dir / "calibration",
                                quick=options.quick), progress)
    produced = options.plots_dir / "calibration" / "joint_torque_gains.yaml"
    cached.write_text(produced.read_text())
    return str(cached)


def _tolerance(value: float | None, unit: str) -> str:
    return f"{value:g} {unit}" if value else "off"


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    from ubot5_experiments.grasp_report import write_reports
    from ubot5_experiments.grasp_scoring import score_trial

    out = options.plots_dir
    out.mkdir(parents=True, exist_ok=True)
    trials = options.trials or (QUICK_TRIALS if options.quick else DEFAULT_TRIALS)
    specs = draw_buckets(options.seed, trials)
    gains_path = _gains_path(options, progress)
    extra = _extra_args(options.extra)
    if extra.trial_ids and not extra.balance:
        raise SystemExit("grasp: --trial-ids is for --balance runs")
    if extra.trial_ids and extra.trial_ids[-1] >= trials:
        raise SystemExit(f"grasp: --trial-ids must be below --trials ({trials})")
    if extra.balance:
        return _run_balancing(options, progress, specs, gains_path, extra.load_model,
                              extra.clearance_m, extra.placement, extra.target_ahead_m,
                              extra.carry_tolerance_m, extra.null_hold_nm_per_rad,
                              extra.grasp_setting, extra.trial_ids,
                              extra.lift_speed_tolerance_m_s or None,
                              extra.hold_yaw_tolerance_rad or None)
    progress.log(f"{trials} trials on robot seed {options.seed}, {options.jobs} job(s); gains "
                 f"{gains_path or 'nominal'}")
    tasks = [_Task(options.seed, i, spec, gains_path) for i, spec in enumerate(specs)]
    logs = [None] * trials
    context = multiprocessing.get_context("spawn")
    with context.Pool(max(1, min(options.jobs, trials))) as pool:
        for done, (index, log) in enumerate(pool.imap_unordered(_run_task, tasks), 1):
            logs[index] = log
            score = score_trial(log)
            progress.update("trials", done, trials,
                            f"#{index}: {'ok' if score['success'] else 'FAIL'} "
                            f"({score['probes']} probes, {score['reason'] or 'held'}, "
                            f"{log.wall_s:.0f} s)")
    scores = [score_trial(log) for log in logs]
    all_errors = {k: [e for s in scores for e in s["normal_errors"][k]]
                  for k in ("used", "thesis", "chord", "force")}
    probes = [s["probes"] for s in scores]
    successes = sum(s["success"] for s in scores)
    metrics = {
        "trials": trials,
        "successes": successes,
        "success_rate": successes / trials,
        "median_probes": finite_median(probes),
        "max_probes": int(max(probes)) if probes else 0,
        "median_final_epsilon": finite_median([s["final_epsilon"] for s in scores]),
        "median_object_displacement_m": finite_median([s["displacement_m"] for s in scores]),
        "max_object_displacement_m": float(max(s["displacement_m"] for s in scores)),
        "median_normal_error_deg": finite_median(all_errors["used"]),
        "median_thesis_normal_error_deg": finite_median(all_errors["thesis"]),
        "median_chord_normal_error_deg": finite_median(all_errors["chord"]),
        "median_force_normal_error_deg": finite_median(all_errors["force"]),
        "peak_probe_force_n": float(max(s["peak_probe_force_n"] for s in scores)),
        # Summed over the trials: when the bucket moved (approach, pushes, retreats).
        "bucket_path_by_phase_m": {phase: float(sum(s["bucket_path_by_phase_m"][phase]
                                                    for s in scores))
                                   for phase in scores[0]["bucket_path_by_phase_m"]},
        "median_lift_m": finite_median([s["lift_m"] for s in scores]),
        "median_slip_m": finite_median([s["slip_m"] for s in scores]),
        "reported_successes": sum(s["reported_success"] for s in scores),
        "failure_reasons": {r: sum(1 for s in scores if not s["success"]
                                   and (s["reason"] or "slipped (truth)") == r)
                            for r in sorted({s["reason"] or "slipped (truth)"
                                             for s in scores if not s["success"]})},
        "robot_seed": options.seed,
        "gains": gains_path or "nominal",
    }
    metrics["targets"] = TARGETS
    metrics["targets_met"] = {
        "success_rate": metrics["success_rate"] >= TARGETS["success_rate"],
        "median_probes": metrics["median_probes"] <= TARGETS["median_probes"],
        "median_object_displacement_m": (metrics["median_object_displacement_m"]
                                         <= TARGETS["median_object_displacement_m"]),
        "median_normal_error_deg": (metrics["median_normal_error_deg"]
                                    <= TARGETS["median_normal_error_deg"]),
    }
    (out / "trials.json").write_text(json.dumps(
        [{k: v for k, v in s.items() if k != "normal_errors"} for s in scores], indent=2))
    artifacts = [out / "trials.json", *write_reports(logs, scores, out)]
    rows = [(i, f"{s['diameter_m']:.3f}", f"{s['mass_kg']:.2f}", f"{s['friction']:.2f}",
             f"{100 * s['offset_m']:.1f}", f"{s['required_squeeze_n']:.1f}", s["probes"],
             f"{s['final_epsilon']:.4f}", f"{100 * s['displacement_m']:.1f}",
             f"{s['median_normal_error_deg']:.1f}", f"{s['peak_probe_force_n']:.1f}",
             f"{100 * s['lift_m']:.1f}" if math.isfinite(s["lift_m"]) else "-",
             f"{1000 * s['slip_m']:.1f}" if math.isfinite(s["slip_m"]) else "-",
             "yes" if s["success"] else "no", s["reason"] or ("held" if s["success"]
                                                              else "slipped"))
            for i, s in enumerate(scores)]
    met = metrics["targets_met"]
    notes = [
        f"success {successes}/{trials} = {100 * metrics['success_rate']:.0f} % (target >= 95 %,"
        f" {'met' if met['success_rate'] else 'not met'}); the grasp machine reported "
        f"{metrics['reported_successes']} successes",
        f"median probes {metrics['median_probes']:g} (target <= 6, "
        f"{'met' if met['median_probes'] else 'not met'}), max {metrics['max_probes']}",
        "median object displacement while probing "
        f"{100 * metrics['median_object_displacement_m']:.2f} cm (target <= 2 cm, "
        f"{'met' if met['median_object_displacement_m'] else 'not met'}),"
        f" max {100 * metrics['max_object_displacement_m']:.1f} cm",
        f"median normal error {metrics['median_normal_error_deg']:.1f} deg (target <= 10 deg, "
        f"{'met' if met['median_normal_error_deg'] else 'not met'}); thesis normal "
        f"{metrics['median_thesis_normal_error_deg']:.1f} deg, force normal "
        f"{metrics['median_force_normal_error_deg']:.1f} deg",
        "bucket path while probing by phase (all trials): " + ", ".join(
            f"{phase} {100 * v:.1f} cm" for phase, v in metrics["bucket_path_by_phase_m"].items()),
        f"peak contact force while probing {metrics['peak_probe_force_n']:.1f} N; failure "
        f"reasons {metrics['failure_reasons']}",
    ]
    return ExperimentResult(
        metrics=metrics,
        table_header=("trial", "diam [m]", "mass [kg]", "mu", "offset [cm]",
                      "needs [N]", "probes", "final eps", "disp [cm]", "normal err [deg]",
                      "peak F [N]", "lift [cm]", "slip [mm]", "success", "reason"),
        table_rows=rows, artifacts=artifacts, notes=notes)


PEDESTAL_CONTACT_N = 1.0  # the robot touching the pedestal harder than this leant on it
PLACEMENT_DRIVE_M = 0.005  # a self-placement that moved the robot more than this drove


def _run_balancing(options, progress, drawn, gains_path, load_model, clearance_m=None,
                   placement=False, target_ahead_m=None, carry_tolerance_m=None,
                   null_hold_nm_per_rad=0.0, grasp_overrides=None, trial_ids=(),
                   lift_speed_tolerance_m_s=None, hold_yaw_tolerance_rad=None):
    """The standard bucket at the drawn offsets, grasped while balancing (the trials
    `trial_ids` of those drawn, default all)."""
    from ubot5_experiments.grasp_balance_harness import PEDESTAL_CLEARANCE_M
    from ubot5_experiments.grasp_harness import BucketSpec
    from ubot5_experiments.grasp_scoring import PROBING, score_trial

    out = options.plots_dir
    specs = [BucketSpec(offset_xy_m=d.offset_xy_m, **STANDARD_BUCKET) for d in drawn]
    indices = list(trial_ids) or list(range(len(specs)))
    trials = len(indices)
    clearance_m = PEDESTAL_CLEARANCE_M if clearance_m is None else clearance_m
    progress.log(f"{trials} trials balancing ({'all' if not trial_ids else indices}), "
                 f"robot seed {options.seed}, load model "
                 f"{load_model}, torso {100 * clearance_m:.1f} cm from the pedestal, "
                 f"hold yaw tolerance {_tolerance(hold_yaw_tolerance_rad, 'rad')}, lift speed "
                 f"tolerance {_tolerance(lift_speed_tolerance_m_s, 'm/s')}, "
                 f"{options.jobs} job(s)")
    tasks = [_Task(options.seed, i, spec, gains_path, balance=True, load_model=load_model,
                   pedestal_clearance_m=clearance_m, placement=placement,
                   target_ahead_m=target_ahead_m, carry_tolerance_m=carry_tolerance_m,
                   null_hold_nm_per_rad=null_hold_nm_per_rad,
                   lift_speed_tolerance_m_s=lift_speed_tolerance_m_s,
                   hold_yaw_tolerance_rad=hold_yaw_tolerance_rad,
                   grasp_settings=tuple(sorted((grasp_overrides or {}).items())))
             for i, spec in enumerate(specs) if i in indices]
    by_trial = {}
    context = multiprocessing.get_context("spawn")
    with context.Pool(max(1, min(options.jobs, trials))) as pool:
        for done, (index, log) in enumerate(pool.imap_unordered(_run_task, tasks), 1):
            score = {"fell": log.fell, "offset_m": float(np.hypot(*log.spec.offset_xy_m))}
            if len(log.samples.get("t", ())):
                score.update({k: v for k, v in score_trial(log).items()
                              if k != "normal_errors"})
                drift = np.linalg.norm(log.base["drift"][:, :2], axis=1)
                # While probing: from where the robot stood when that probing began (the
                # placement probe, or the grasp's after the robot placed itself).
                stage_drift = np.linalg.norm(log.base["stage_drift"][:, :2], axis=1)
                probing = np.array([p.removeprefix("place_") in PROBING
                                    for p in log.samples["phase"]])
                score["probing_drift_m"] = (float(stage_drift[probing].max()) if probing.any()
                                            else 0.0)
                score["max_drift_m"] = float(drift.max())
                score["pitch_range_deg"] = [float(np.degrees(log.base["pitch"].min())),
                                            float(np.degrees(log.base["pitch"].max()))]
                pedestal = log.base["pedestal_force"]
                score["peak_pedestal_force_n"] = float(pedestal.max())
                touching = np.flatnonzero(pedestal > PEDESTAL_CONTACT_N)
                score["pedestal_contact_phase"] = (log.samples["phase"][touching[0]]
                                                   if touching.size else None)
                score["max_payload_kg"] = float(log.base["payload_kg"].max())
                score["saturated_fraction"] = float(log.base["saturated"].mean())
            score["placement"] = log.placement
            score["leant_on_pedestal"] = (score.get("peak_pedestal_force_n", 0.0)
                                          > PEDESTAL_CONTACT_N)
            score["held_ignoring_pedestal"] = bool(score.get("success", False)) and not log.fell
            score["success"] = score["held_ignoring_pedestal"] and not score["leant_on_pedestal"]
            score["trial"] = index
            by_trial[index] = score
            progress.update("trials", done, trials,
                            f"#{index}: {'ok' if score['success'] else 'FAIL'} "
                            f"({'fell, ' if log.fell else ''}"
                            f"{'leant on the pedestal, ' if score['leant_on_pedestal'] else ''}"
                            f"{score.get('reason') or 'held'}, "
                            f"drift {100 * score.get('max_drift_m', math.nan):.1f} cm, "
                            f"{log.wall_s:.0f} s)")
    scores = [by_trial[i] for i in indices]
    successes = sum(s["success"] for s in scores)
    metrics = {
        "mode": "balance", "trials": trials, "trial_ids": indices, "successes": successes,
        "success_rate": successes / trials, "falls": sum(s["fell"] for s in scores),
        "leant_on_pedestal": sum(s["leant_on_pedestal"] for s in scores),
        "leant_on_pedestal_while_probing": sum(
            (s.get("pedestal_contact_phase") or "").removeprefix("place_") in PROBING
            for s in scores),
        "placement": placement,
        "placement_drives": sum(abs(s["placement"].get("travelled_m") or 0.0)
                                > PLACEMENT_DRIVE_M for s in scores),
        "median_placement_drive_m": finite_median([
            s["placement"].get("travelled_m") for s in scores
            if abs(s["placement"].get("travelled_m") or 0.0) > PLACEMENT_DRIVE_M]),
        "reach_clamped_trials": sum(s["placement"].get("reach_clamps", 0) > 0
                                    for s in scores),
        "pedestal_contacts_by_first_phase": {
            phase: sum(s.get("pedestal_contact_phase") == phase for s in scores)
            for phase in sorted({s.get("pedestal_contact_phase") for s in scores} - {None})},
        "pedestal_clearance_m": clearance_m,
        "successes_ignoring_pedestal_contact": sum(s["held_ignoring_pedestal"] for s in scores),
        "load_model": load_model,
        "carry_position_tolerance_m": carry_tolerance_m,
        "lift_speed_tolerance_m_s": lift_speed_tolerance_m_s,
        "hold_yaw_tolerance_rad": hold_yaw_tolerance_rad,
        "null_hold_nm_per_rad": null_hold_nm_per_rad,
        "residual_threshold": (grasp_overrides or {}).get("residual_threshold"),
        "grasp_setting_overrides": grasp_overrides or {},
        "median_probing_drift_m": finite_median([s.get("probing_drift_m") for s in scores]),
        "max_probing_drift_m": max(s.get("probing_drift_m", 0.0) for s in scores),
        "median_max_drift_m": finite_median([s.get("max_drift_m") for s in scores]),
        "max_drift_m": max(s.get("max_drift_m", 0.0) for s in scores),
        "median_probes": finite_median([s.get("probes") for s in scores]),
        "median_lift_m": finite_median([s.get("lift_m") for s in scores]),
        "median_object_displacement_m": finite_median([s.get("displacement_m") for s in scores]),
        "robot_seed": options.seed, "gains": gains_path or "nominal",
        "bucket": STANDARD_BUCKET, "targets": BALANCE_TARGETS,
    }
    metrics["targets_met"] = {"success_rate": metrics["success_rate"]
                              >= BALANCE_TARGETS["success_rate"], "falls": metrics["falls"] == 0}
    (out / "trials.json").write_text(json.dumps(scores, indent=2))

    def cm(value):
        return f"{100 * value:.1f}" if value is not None and math.isfinite(value) else "-"

    rows = [(s["trial"], cm(s["offset_m"]), s.get("probes", "-"), cm(s.get("probing_drift_m")),
             cm(s.get("max_drift_m")), cm(s.get("lift_m")),
             "-" if s.get("slip_m") is None or not math.isfinite(s["slip_m"])
             else f"{1000 * s['slip_m']:.1f}",
             "yes" if s["fell"] else "no", "yes" if s["leant_on_pedestal"] else "no",
             "yes" if s["success"] else "no", s.get("reason") or ("held" if s["success"]
                                                                  else "-"))
            for s in scores]
    notes = [f"balancing: success {successes}/{trials} = {100 * metrics['success_rate']:.0f} % "
             f"(target >= 80 %), falls {metrics['falls']}, leant on the pedestal "
             f"{metrics['leant_on_pedestal']} ({metrics['leant_on_pedestal_while_probing']} while "
             f"probing; first phases {metrics['pedestal_contacts_by_first_phase']}; held "
             f"ignoring that {metrics['successes_ignoring_pedestal_contact']}); "
             "base drift while probing median "
             f"{cm(metrics['median_probing_drift_m'])} cm, max "
             f"{cm(metrics['max_probing_drift_m'])} cm; over the whole grasp median "
             f"{cm(metrics['median_max_drift_m'])} cm, max {cm(metrics['max_drift_m'])} cm"]
    return ExperimentResult(
        metrics=metrics,
        table_header=("trial", "offset [cm]", "probes", "probing drift [cm]",
                      "max drift [cm]", "lift [cm]", "slip [mm]", "fell", "leant on pedestal",
                      "success", "reason"),
        table_rows=rows, artifacts=[out / "trials.json"], notes=notes)
