"""Scoring of grasp trials against the simulator's truth (evaluation only).

A trial succeeds when the bucket's centre of mass is at least `LIFT_MIN_M` above where it
stood throughout the grasp machine's hold phase (5 s) and it slips less than `SLIP_MAX_M`
relative to the end-effectors over that time. Object displacement "during probing" is the
largest horizontal distance of the bucket's centre from where it stood, up to the squeeze.
Normal errors compare each estimated inward normal with the true one at the estimated
contact (the horizontal direction from the end-effector to the bucket's axis, when the probe
finished).
"""

from __future__ import annotations

import math

import numpy as np

from ubot5_experiments.framework import finite_median

LIFT_MIN_M = 0.05
SLIP_MAX_M = 0.01
HOLD_MIN_S = 5.0
PROBING = ("move_to_start", "enter_compliant", "approach", "push", "retract")


def _angle_deg(a, b) -> float:
    a, b = np.asarray(a, float)[:2], np.asarray(b, float)[:2]
    c = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _phase_mask(log, phases) -> np.ndarray:
    return np.array([p in phases for p in log.samples["phase"]], dtype=bool)


def normal_errors(log) -> dict[str, list[float]]:
    """Per probe and arm: errors [deg] of the normal used, the thesis's (displacement),
    the chord's and the force's (None entries left out)."""
    out = {"used": [], "thesis": [], "chord": [], "force": []}
    for record, center in zip(log.records, log.truth_at_record):
        for contact in record.contacts:
            true_in = (center - contact.end_effector_m)[:2]
            out["used"].append(_angle_deg(contact.normal, true_in))
            out["thesis"].append(_angle_deg(contact.displacement_normal, true_in))
            if contact.chord_normal is not None:
                out["chord"].append(_angle_deg(contact.chord_normal, true_in))
            if contact.force_normal is not None:
                out["force"].append(_angle_deg(contact.force_normal, true_in))
    return out


def bucket_path_by_phase_m(samples) -> dict[str, float]:
    """When the bucket moved while probing: its horizontal path length [m] per probing phase
    (50 Hz samples; a step is counted in the phase of the sample that ends it)."""
    phases = samples["phase"]
    steps = np.linalg.norm(np.diff(np.asarray(samples["bucket"])[:, :2], axis=0), axis=1)
    out = {phase: 0.0 for phase in PROBING}
    for phase, step in zip(phases[1:], steps):
        if phase in out:
            out[phase] += float(step)
    return out


def score_trial(log) -> dict:
    """The trial's numbers (truth-scored) for the tables and the metrics."""
    s = log.samples
    t = s["t"]
    bucket = s["bucket"]
    start = bucket[0]
    probing = _phase_mask(log, PROBING)
    horizontal = np.linalg.norm(bucket[:, :2] - start[:2], axis=1)
    displacement = float(horizontal[probing].max()) if probing.any() else 0.0
    forces = np.maximum(s["left_force"], s["right_force"])
    peak_probe_force = float(forces[probing].max()) if probing.any() else 0.0
    hold = _phase_mask(log, ("hold",))
    hold_s = float(t[hold][-1] - t[hold][0]) if hold.sum() > 1 else 0.0
    lift = float("nan")
    slip = float("nan")
    success = False
    if hold.any():
        rise = bucket[hold, 2] - start[2]
        lift = float(rise.min())
        hands = 0.5 * (s["left_true"][hold, 2] + s["right_true"][hold, 2])
        relative = bucket[hold, 2] - hands
        slip = float(relative[0] - relative.min())
        success = (lift >= LIFT_MIN_M and slip < SLIP_MAX_M
                   and hold_s >= HOLD_MIN_S - 0.05)
    outcome = log.outcome
    errors = normal_errors(log)
    spec = log.spec
    return {
        "diameter_m": spec.diameter_m, "mass_kg": spec.mass_kg, "friction": spec.friction,
        "offset_m": float(np.hypot(*spec.offset_xy_m)),
        "required_squeeze_n": spec.mass_kg * 9.81 / (2 * spec.friction),
        "probes": len(log.records),
        "final_epsilon": (float(log.records[-1].epsilon) if log.records else float("nan")),
        "displacement_m": displacement,
        "median_normal_error_deg": finite_median(errors["used"]),
        "peak_probe_force_n": peak_probe_force,
        "lift_m": lift, "slip_m": slip, "hold_s": hold_s,
        "success": bool(success),
        "reported_success": bool(outcome is not None and outcome.success),
        "reason": "" if outcome is None else outcome.reason,
        "message": "timeout" if outcome is None else outcome.message,
        "normal_errors": errors,
        "bucket_path_by_phase_m": bucket_path_by_phase_m(s),
        "wall_s": log.wall_s,
    }
