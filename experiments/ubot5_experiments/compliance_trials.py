"""In-process trials of the compliance controller (issue 5) on the simulator core.

`CompliantArmRig` steps the simulator at 2 kHz and runs the controller cores at 500 Hz on
what the robot's software may see (encoders, measured currents); the fixture force and the
simulator's truth (contact forces) are used only to drive and score the trials.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import yaml
from ubot5_description.joint_torque_gains import load_gains
from ubot5_driver.arm_compliance import ArmComplianceController, ComplianceConfig
from ubot5_sim.pybullet_world import WallSegment
from ubot5_sim.simulator import SimConfig, Ubot5Simulator

from ubot5_experiments.force_accuracy.robot_harness import CHUNK_STEPS


def _repo_root():
    from pathlib import Path

    return Path(__file__).resolve().parents[2]


def bumper_posture() -> dict[str, float]:
    """The bumper posture of both arms (issue 4), joint -> [rad]."""
    path = _repo_root() / "ros2_ws" / "src" / "ubot5_force" / "config" / "bumper_posture.yaml"
    doc = yaml.safe_load(path.read_text())["bumper_posture"]
    return dict(zip(doc["joint_names"], doc["positions_rad"]))


def calibrated_gains() -> dict:
    """The joint torque gains calibrated on the seed-0 robot (ubot5_driver config)."""
    return load_gains(_repo_root() / "ros2_ws" / "src" / "ubot5_driver" / "config"
                      / "joint_torque_gains.yaml")


@dataclass
class Trace:
    """500 Hz samples of one arm: time [s], end-effector and equilibrium [m], requested
    currents [A] (before the limits; NaN in position modes), the motors' true currents [A]
    (simulator truth, NaN in position modes), fixture force [N]."""

    t_s: np.ndarray
    endpoint_m: np.ndarray
    equilibrium_m: np.ndarray
    requested_a: np.ndarray
    true_a: np.ndarray
    force_n: np.ndarray


class CompliantArmRig:
    """The simulated robot with compliance controllers on the chosen arms."""

    def __init__(self, seed: int, config: ComplianceConfig, arms=("right",),
                 sim_config: SimConfig | None = None):
        posture = bumper_posture()
        self.sim = Ubot5Simulator(sim_config or SimConfig(seed=seed,
                                                          initial_positions_rad=posture))
        gains = calibrated_gains()
        self.controllers = {arm: ArmComplianceController(arm, config, gains) for arm in arms}
        self._idx = {arm: [self.sim.joint_names.index(n) for n in c.joint_names]
                     for arm, c in self.controllers.items()}
        self.last = {}

    def set_mode(self, mode: str) -> None:
        for c in self.controllers.values():
            c.set_mode(mode)

    def step(self, probe=None, physics_steps: int = CHUNK_STEPS):
        """One control cycle after `physics_steps` physics steps (4: 500 Hz); the commands of
        each arm. `probe()` (evaluation) is called after every physics step."""
        sim = self.sim
        if probe is None:
            sim.step(physics_steps)
        else:
            for _ in range(physics_steps):
                sim.step(1)
                probe()
        q, qd = sim.joint_state()
        currents = sim.measured_currents_a()
        for arm, ctl in self.controllers.items():
            idx = self._idx[arm]
            cmd = ctl.update(sim.time_s, q[idx], qd[idx], currents[idx])
            if cmd.currents_a is not None:
                sim.command_currents(cmd.joint_names, cmd.currents_a)
            else:
                sim.command_positions(cmd.joint_names, cmd.positions_rad)
            self.last[arm] = cmd
        return self.last

    def run(self, seconds: float, arm: str = "right", force_fn=None, on_step=None) -> Trace:
        """Run `seconds` [s]; `force_fn(t)` [N] (base frame) on `arm`'s fixture while it runs."""
        n = max(1, int(round(seconds / (CHUNK_STEPS * self.sim.dt_s))))
        t, x, eq, req, true, f = [], [], [], [], [], []
        start = self.sim.time_s
        for _ in range(n):
            force = None
            if force_fn is not None:
                force = np.asarray(force_fn(self.sim.time_s - start), dtype=float)
                self.sim.apply_endpoint_force(arm, force)
            cmd = self.step()[arm]
            if on_step is not None:
                on_step(self)
            t.append(self.sim.time_s)
            x.append(cmd.endpoint_position_m)
            eq.append(cmd.equilibrium_m)
            compliant = cmd.requested_currents_a is not None
            req.append(cmd.requested_currents_a if compliant else np.full(4, np.nan))
            true.append(self.true_currents_a(arm) if compliant else np.full(4, np.nan))
            f.append(force if force is not None else np.zeros(3))
        if force_fn is not None:
            self.sim.clear_endpoint_force(arm)
        return Trace(np.array(t), np.array(x), np.array(eq), np.array(req), np.array(true),
                     np.array(f))

    def true_currents_a(self, arm: str) -> np.ndarray:
        """Truth (evaluation): the arm's motor currents now [A]."""
        return self.sim.true_current_a[self._idx[arm]].copy()

    def rated_current_a(self, arm: str = "right") -> np.ndarray:
        return self.controllers[arm].continuous_current_a

    def close(self) -> None:
        self.sim.close()


def commanded_stiffness_n_per_m(config: ComplianceConfig, direction) -> float:
    """The springs' stiffness along a horizontal or vertical unit direction [N/m]."""
    u = np.asarray(direction, dtype=float)
    s = config.springs
    if abs(u[2]) < 1e-9:
        return s.radial_stiffness_n_per_m
    if abs(u[0]) < 1e-9 and abs(u[1]) < 1e-9:
        return s.vertical_stiffness_up_n_per_m if u[2] > 0 else s.vertical_stiffness_down_n_per_m
    raise ValueError("stiffness directions must be horizontal or vertical")


def current_ratios(trace: Trace, rated_a: np.ndarray) -> dict:
    """Over the trace's compliant samples: the peak true motor current / continuous rating,
    the peak requested (before the limits) / rating, and the fraction of samples in which a
    request was limited."""
    def peak(values):
        ratios = np.abs(values) / rated_a
        return float(np.nanmax(ratios)) if np.isfinite(ratios).any() else 0.0

    requested = np.abs(trace.requested_a) / rated_a
    valid = np.isfinite(requested).all(axis=1)
    limited = (requested[valid] > 1.0 + 1e-9).any(axis=1)
    return {"max_current_ratio": peak(trace.true_a),
            "max_requested_current_ratio": peak(trace.requested_a),
            "limited_fraction": float(limited.mean()) if valid.any() else 0.0}


def stiffness_trial(seed: int, config: ComplianceConfig, direction, force_max_n: float,
                    ramp_s: float = 4.0, fit_from: float = 0.6) -> dict:
    """Loading ramp of the fixture force along `direction` from 0 to `force_max_n` over
    `ramp_s`, then unloading. The stiffness is the slope of force over deflection (along the
    force) on the loading branch above `fit_from` x the maximum, where the arm slides past
    its static friction (below, the joints stick and the deflection lags)."""
    u = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    rig = CompliantArmRig(seed, config)
    try:
        rig.run(0.3)
        rig.set_mode("compliant")
        rig.run(0.5)

        def force(t):
            up = min(t / ramp_s, 1.0)
            down = max(0.0, min((t - ramp_s) / ramp_s, 1.0))
            return force_max_n * (up - down) * u

        trace = rig.run(2 * ramp_s + 0.5, force_fn=force)
        rated = rig.rated_current_a()
    finally:
        rig.close()
    magnitude = trace.force_n @ u
    deflection = (trace.endpoint_m - trace.equilibrium_m) @ u
    n_up = int(round(ramp_s / (CHUNK_STEPS / 2000.0)))
    loading = slice(0, n_up)
    select = magnitude[loading] >= fit_from * force_max_n
    slope, offset = np.polyfit(deflection[loading][select], magnitude[loading][select], 1)
    commanded = commanded_stiffness_n_per_m(config, u)
    return {"direction": u.tolist(), "force_max_n": force_max_n,
            "stiffness_commanded_n_per_m": commanded, "stiffness_measured_n_per_m": slope,
            "stiffness_error_pct": 100.0 * abs(slope - commanded) / commanded,
            "friction_offset_n": offset, **current_ratios(trace, rated),
            "trace": {"force_n": magnitude, "deflection_m": deflection, "n_loading": n_up}}


def step_trial(seed: int, config: ComplianceConfig, direction, step_m: float = 0.05,
               duration_s: float = 2.5, band_fraction: float = 0.05) -> dict:
    """Free-space response to an equilibrium step of `step_m` along `direction`.

    settling time: from the step until the end-effector stays within `band_fraction` x step
    of its final position (mean of the last 0.2 s); steady-state error: |final - target|;
    oscillation: end-effector travel in the last 0.5 s (a sustained oscillation keeps it up).
    """
    u = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    rig = CompliantArmRig(seed, config)
    try:
        rig.run(0.3)
        rig.set_mode("compliant")
        rig.run(0.6)
        ctl = rig.controllers["right"]
        start = ctl.equilibrium_m
        target = start + step_m * u
        ctl.set_equilibrium_target(target, speed_m_s=1e3)  # a step
        trace = rig.run(duration_s)
        rated = rig.rated_current_a()
    finally:
        rig.close()
    t = trace.t_s - trace.t_s[0]
    n_tail = max(1, int(round(0.2 / (t[1] - t[0]))))
    final = trace.endpoint_m[-n_tail:].mean(axis=0)
    distance = np.linalg.norm(trace.endpoint_m - final, axis=1)
    outside = np.flatnonzero(distance > band_fraction * step_m)
    settling = float(t[outside[-1]] + (t[1] - t[0])) if outside.size else 0.0
    n_last = int(round(0.5 / (t[1] - t[0])))
    travel = float(np.sum(np.linalg.norm(np.diff(trace.endpoint_m[-n_last:], axis=0),
                                         axis=1)))
    return {"direction": u.tolist(), "step_m": step_m, "settling_time_s": settling,
            "steady_state_error_m": float(np.linalg.norm(final - target)),
            "tail_travel_m": travel, **current_ratios(trace, rated),
            "trace": {"t_s": t, "error_m": np.linalg.norm(trace.endpoint_m - target, axis=1),
                      "progress_m": (trace.endpoint_m - start) @ u}}


def drive_mode_available() -> bool:
    """Whether the simulator has the free-base "drive" mode."""
    try:
        sim = Ubot5Simulator(SimConfig(mode="drive"))
    except Exception:  # noqa: BLE001 - an older simulator rejects the mode
        return False
    sim.close()
    return True


@functools.lru_cache(maxsize=1)
def _pinocchio_robot():
    import pinocchio as pin
    from ubot5_description.paths import urdf_path

    model = pin.buildModelFromUrdf(str(urdf_path()))
    return model, model.createData()


def reflected_mass_along_x_kg(arm: str, positions_rad) -> float:
    """The arm's effective mass at its end-effector centre along the base's x axis (the
    driving direction), 1 / (e_x^T J M^-1 J^T e_x) over the arm's 4 joints, base held [kg]."""
    import pinocchio as pin

    model, data = _pinocchio_robot()
    joints = [model.getJointId(f"{arm}_arm_{j}_joint") for j in ("tilt", "pan", "twist", "elbow")]
    iq = [model.joints[j].idx_q for j in joints]
    iv = [model.joints[j].idx_v for j in joints]
    q = pin.neutral(model)
    q[iq] = positions_rad
    inertia = pin.crba(model, data, q)
    inertia = np.triu(inertia) + np.triu(inertia, 1).T
    frame = model.getFrameId(f"{arm}_end_effector")
    pin.computeJointJacobians(model, data, q)
    jx = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[0, iv]
    return float(1.0 / (jx @ np.linalg.solve(inertia[np.ix_(iv, iv)], jx)))


def low_mass_bumper_posture(resolution_deg: float = 2.0) -> dict[str, float]:
    """Both arms: among the postures that satisfy the bumper restrictions of
    `bumper_posture.yaml` (height, margin ahead of the body, pan and twist fixed, the
    singularity guard), the one with the least reflected mass along x (thesis ch. 4: a
    bumper posture is chosen by what the arm senses and passes on along the driving
    direction). Joint -> [rad]."""
    from ubot5_force.arm_kinematics import load_arm
    from ubot5_force.posture_search import BumperRestrictions, bumper_feasible, evaluate

    path = _repo_root() / "ros2_ws" / "src" / "ubot5_force" / "config" / "bumper_posture.yaml"
    doc = yaml.safe_load(path.read_text())["bumper_posture"]
    restrictions = BumperRestrictions(**{k: v for k, v in doc["restrictions"].items()})
    guard = doc["produced_by"]["min_singular_value_m_per_rad"]
    geom = load_arm("right")
    step = np.radians(resolution_deg)
    best = (math.inf, None)
    for tilt in np.arange(geom.lower[0], geom.upper[0] + 1e-9, step):
        for elbow in np.arange(geom.lower[3], geom.upper[3] + 1e-9, step):
            q = np.array([tilt, restrictions.pan_rad, restrictions.twist_rad, elbow])
            values = evaluate(geom, q[None, :])
            if not (bumper_feasible(geom, values["position"], restrictions)[0]
                    and values["sigma_min"][0] >= guard):
                continue
            mass = reflected_mass_along_x_kg("right", q)
            if mass < best[0]:
                best = (mass, q)
    if best[1] is None:
        raise ValueError("no posture satisfies the bumper restrictions")
    names = ("tilt", "pan", "twist", "elbow")
    return {f"{side}_arm_{n}_joint": float(v) for side in ("left", "right")
            for n, v in zip(names, best[1])}


END_EFFECTOR_LINKS = ("left_end_effector", "right_end_effector")


@dataclass(frozen=True)
class OracleReflex:
    """An evaluation-only bound, not a controller: `delay_s` [s] after the first true
    contact (simulator truth, so no detector could be faster), both compliant arms add a
    backward push of `force_n` [N] along the base's -x (a force profile with a 0.1 ms ramp),
    and the controllers run at every physics step (2 kHz) for the whole trial. The push is held
    to the end of the trial, so only the impact is scored, not a release."""

    force_n: float
    delay_s: float
    hold_s: float = 2.0  # past the trial's end: no release (a second impact) is scored
IMPACT_IMPULSE_WINDOW_S = 0.1  # the impulse of the impact phase: first contact to the stop order


def impact_trial(seed: int, config: ComplianceConfig, mode: str, speed_m_s: float = 0.3,
                 wall_x_m: float = 0.70, reaction_s: float = 0.1, after_s: float = 1.0,
                 posture: dict | None = None, physics_rate_hz: float = 2000.0,
                 record_arms: bool = False, reflex: OracleReflex | None = None) -> dict:
    """Drive at `speed_m_s` into a wall with both arms in the bumper posture, held stiff
    (`mode` "hold") or compliant. The base is told to stop `reaction_s` after the first
    contact (the same rule for both: a bump detector's latency).

    Scored on the simulator's truth at every physics step (2 kHz), unfiltered: the normal
    contact force between the end-effectors and the wall [N] (sum over both end-effectors and
    all contact points) and its peak; its impulse over the first `IMPACT_IMPULSE_WINDOW_S`
    after the first contact and over the whole trial [N s]; the peak deceleration of the
    base along its heading [m/s^2] (finite difference of the base velocity per step), overall
    and before the stop order (the impact's, not the wheels' braking); contacts
    of other links with the wall (body collisions) separately. `posture`: both arms' joint
    positions [rad] (default: the bumper posture). `physics_rate_hz`: the controllers run
    every 4 physics steps (500 Hz at the default 2 kHz; 1 kHz gives the maze's 250 Hz), or at
    every step with an `OracleReflex` (compliant mode only)."""
    if reflex is not None and mode != "compliant":
        raise ValueError("an oracle reflex needs compliant mode")
    physics_steps = 1 if reflex is not None else CHUNK_STEPS
    cfg = SimConfig(seed=seed, mode="drive", initial_positions_rad=posture or bumper_posture(),
                    physics_rate_hz=physics_rate_hz)
    rig = CompliantArmRig(seed, config, arms=("left", "right"), sim_config=cfg)
    sim = rig.sim
    force, other, times, velocity, per_link = [], [], [], [], []
    arm_log = []

    def probe():
        times.append(sim.time_s)
        ee = dict.fromkeys(END_EFFECTOR_LINKS, 0.0)
        body = 0.0
        for link, _, _, f in sim.world.contacts_with_robot():
            if link in ee:
                ee[link] += f
            else:
                body += f
        force.append(sum(ee.values()))
        per_link.append([ee[link] for link in END_EFFECTOR_LINKS])
        other.append(body)
        heading = sim.world.rotation_world_from_base()[:, 0]
        velocity.append(float(sim.world.base_velocity()[0] @ heading))
        if record_arms:
            q, qd = sim.joint_state()
            arm_log.append((q.copy(), qd.copy(), sim.true_current_a.copy(),
                            sim.servo.mode.copy()))

    try:
        rig.run(0.5)
        rig.set_mode(mode)
        rig.run(0.5)
        sim.spawn_walls([WallSegment(wall_x_m, -1.5, wall_x_m, 1.5)])
        contact_s = None
        speed_at_contact = float("nan")
        limit_s = 10.0 + wall_x_m / speed_m_s
        start = sim.time_s
        ratio = requested_ratio = 0.0
        reflex_started = False
        while sim.time_s - start < limit_s:
            if contact_s is not None and sim.time_s - contact_s > after_s:
                break
            stop = contact_s is not None and sim.time_s - contact_s >= reaction_s
            sim.command_base_velocity(0.0 if stop else speed_m_s, 0.0)
            if (reflex is not None and not reflex_started and contact_s is not None
                    and sim.time_s - contact_s >= reflex.delay_s - 1e-9):
                for ctl in rig.controllers.values():
                    ctl.start_force_profile((-1.0, 0.0, 0.0), reflex.force_n, 1e-4,
                                            reflex.hold_s, sim.time_s)
                reflex_started = True
            commands = rig.step(probe, physics_steps)
            for arm, cmd in commands.items():
                if cmd.requested_currents_a is not None:
                    rated = rig.rated_current_a(arm)
                    requested_ratio = max(requested_ratio, float(np.max(
                        np.abs(cmd.requested_currents_a) / rated)))
                    ratio = max(ratio, float(np.max(np.abs(rig.true_currents_a(arm)) / rated)))
            if contact_s is None and (force[-1] > 0 or other[-1] > 0):
                hit = next(i for i in range(len(force)) if force[i] > 0 or other[i] > 0)
                contact_s = times[hit]
                speed_at_contact = velocity[hit]
        if contact_s is None:
            raise RuntimeError(f"no wall contact within {limit_s} s")
        joint_names = sim.joint_names
    finally:
        rig.close()
    f = np.array(force)
    t = np.array(times) - contact_s
    dt = float(np.median(np.diff(times)))
    v = np.array(velocity)
    acceleration = np.diff(v, prepend=v[0]) / dt
    after = t >= 0
    impact = after & (t < IMPACT_IMPULSE_WINDOW_S)
    result = {"mode": mode, "speed_m_s": speed_m_s, "speed_at_contact_m_s": speed_at_contact,
              "reflex": None if reflex is None else {"force_n": reflex.force_n,
                                                     "delay_s": reflex.delay_s},
              "peak_force_n": float(f.max()),
              "peak_force_time_ms": float(1000 * t[int(np.argmax(f))]),
              "peak_force_per_end_effector_n": np.array(per_link).max(axis=0).tolist(),
              "impulse_impact_n_s": float(f[impact].sum() * dt),
              "impulse_total_n_s": float(f.sum() * dt),
              "peak_deceleration_m_s2": float(-acceleration[after].min()),
              "peak_deceleration_before_stop_m_s2": float(
                  -acceleration[after & (t < reaction_s)].min()),
              "peak_body_contact_force_n": float(np.max(other)),
              "max_current_ratio": ratio, "max_requested_current_ratio": requested_ratio,
              "trace": {"t_s": t, "force_n": f, "body_force_n": np.array(other),
                        "base_speed_m_s": v, "base_acceleration_m_s2": acceleration}}
    # The first contact episode (until the force first returns to zero): for an arm of
    # reflected mass m hitting with restitution e its impulse is m v (1 + e).
    start = int(np.argmax(after & (f > 0)))
    gap = np.flatnonzero(f[start:] <= 0)
    end = start + (int(gap[0]) if gap.size else len(f) - start)
    result["first_episode_ms"] = float(1000 * (end - start) * dt)
    result["impulse_first_episode_n_s"] = float(f[start:end].sum() * dt)
    if record_arms:
        q, qd, current, modes = (np.array(x) for x in zip(*arm_log))
        result["trace"].update({"joint_names": joint_names, "q_rad": q, "qd_rad_s": qd,
                                "current_a": current, "servo_mode": modes})
    return result
