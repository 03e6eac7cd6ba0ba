"""One grasp trial in-process: the simulator core in `stand` mode with a bucket, both arms'
compliance controller cores (ubot5_driver.arm_compliance), the endpoint-force estimator core
(ubot5_force) and the grasp state machine (ubot5_grasp) that the `grasp` node runs.

The software side sees encoder positions and velocities and measured motor currents only
(`_Software`); the bucket's pose, the true end-effector positions and the contact forces are
read by `_Truth`, for scoring only. Physics 2 kHz, controllers 500 Hz, grasp machine 100 Hz.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

CONTROL_STEPS = 4  # physics steps per control cycle: 500 Hz at 2 kHz
MACHINE_EVERY = 5  # control cycles per grasp-machine step: 100 Hz
LOG_EVERY = 10  # control cycles per logged sample: 50 Hz
ARMS = ("left", "right")
# Torso front (x) of the robot in the base frame [m] and the gap left before a bucket.
TORSO_FRONT_M = 0.08
BUCKET_GAP_M = 0.05
PEDESTAL_TOP_M = 0.43  # world z of the bucket's base
BUCKET_HEIGHT_M = 0.25


@dataclass(frozen=True)
class BucketSpec:
    diameter_m: float
    mass_kg: float
    friction: float
    offset_xy_m: tuple  # true centre minus the centre the goal gives [m]

    def nominal_center_xy_m(self) -> np.ndarray:
        """Where the goal says the bucket is (base frame x, y) [m]."""
        return np.array([TORSO_FRONT_M + BUCKET_GAP_M + self.diameter_m / 2, 0.0])


@dataclass
class TrialLog:
    """What one trial produced: the machine's records, the outcome and a time series."""

    spec: BucketSpec
    records: list
    outcome: object
    samples: dict = field(default_factory=dict)  # name -> list of values (50 Hz)
    events: list = field(default_factory=list)  # (t, phase)
    truth_at_record: list = field(default_factory=list)  # bucket centre (world) per probe
    touching: set = field(default_factory=set)  # robot links that touched the bucket
    wall_s: float = 0.0


class _Truth:
    """Evaluation-only view of the simulator."""

    def __init__(self, sim, bucket_name: str):
        self._sim = sim
        self.bucket_name = bucket_name
        self._body = sim.world._objects[bucket_name][0]

    def bucket_position_m(self) -> np.ndarray:
        return self._sim.world.object_pose(self.bucket_name)[0]

    def end_effector_m(self, arm: str) -> np.ndarray:
        return self._sim.world.link_pose(f"{arm}_end_effector")[0]

    def robot_force_on_bucket_n(self) -> tuple[np.ndarray, set]:
        """Net contact force of the robot on the bucket (world axes) [N] and the links that
        touch it."""
        world = self._sim.world
        names = {index: name for name, index in world.link_index.items()}
        total, links = np.zeros(3), set()
        for c in world._p.getContactPoints(bodyA=world.robot_id, bodyB=self._body):
            # c[7]: normal on B (the bucket) pointing from B to A: the force on B is -normal.
            total -= (c[9] * np.asarray(c[7]) + c[10] * np.asarray(c[11])
                      + c[12] * np.asarray(c[13]))
            links.add(names.get(c[3], "base_link"))
        return total, links

    def contact_force_n(self, arm: str) -> float:
        """Magnitude of the bucket's contact force on one end-effector (normal + friction)."""
        world = self._sim.world
        p = world._p
        link = world.link_index[f"{arm}_end_effector"]
        total = np.zeros(3)
        for c in p.getContactPoints(bodyA=world.robot_id, bodyB=self._body, linkIndexA=link):
            total += (c[9] * np.asarray(c[7]) + c[10] * np.asarray(c[11])
                      + c[12] * np.asarray(c[13]))
        return float(np.linalg.norm(total))


class _Software:
    """The robot's software in-process: compliance controllers and the force estimator, fed
    with what the sensors report; carries out the grasp machine's orders."""

    def __init__(self, sim, compliance_config, gains, estimator_gains):
        from ubot5_driver.arm_compliance import ArmComplianceController
        from ubot5_force.force_estimator import EstimatorConfig, ForceEstimator

        self.sim = sim
        self.controllers = {arm: ArmComplianceController(arm, compliance_config, gains=gains)
                            for arm in ARMS}
        self._idx = {arm: np.array([sim.joint_names.index(n)
                                    for n in self.controllers[arm].joint_names])
                     for arm in ARMS}
        self.estimator = ForceEstimator(EstimatorConfig(auto_tare=False),
                                        joint_gains=estimator_gains)
        self.commands = {}
        self.force_n = {arm: None for arm in ARMS}
        self.errors: list[str] = []
        self._q = self._i = None

    def control_cycle(self, t_s: float) -> None:
        q, qd = self.sim.joint_state()
        currents = self.sim.measured_currents_a()
        self._q, self._i = q, currents
        for arm, ctl in self.controllers.items():
            idx = self._idx[arm]
            cmd = ctl.update(t_s, q[idx], qd[idx], currents[idx])
            if cmd.currents_a is not None:
                self.sim.command_currents(cmd.joint_names, cmd.currents_a)
            else:
                self.sim.command_positions(cmd.joint_names, cmd.positions_rad)
            self.commands[arm] = cmd

    def estimate_forces(self, t_s: float) -> None:
        from ubot5_force.force_estimator import ForceEstimatorError

        try:
            est = self.estimator.update(t_s, self.sim.joint_names, self._q, self._i)
        except ForceEstimatorError as exc:
            self.errors.append(str(exc))
            return
        for k, arm in enumerate(ARMS):
            self.force_n[arm] = (est.force_filtered_n[k].copy() if est.valid[k] else None)

    def sense(self) -> dict:
        from ubot5_grasp.grasp_machine import ArmSense

        return {arm: ArmSense(mode=c.mode, endpoint_m=c.endpoint_position_m,
                              equilibrium_m=c.equilibrium_m, spring_force_n=c.spring_force_n,
                              profile_active=c.profile_active, inputs_fresh=c.inputs_fresh,
                              force_n=self.force_n[arm])
                for arm, c in self.commands.items()}

    def carry_out(self, t_s: float, orders: dict) -> str | None:
        """Apply the orders; returns an error text when the controller refuses one."""
        from ubot5_driver.arm_compliance import ComplianceError, EndpointTargetError

        for arm, order in orders.items():
            ctl = self.controllers[arm]
            try:
                if order.tare:
                    self.estimator.tare(arm, self.sim.joint_names, self._q, self._i,
                                        stamp_s=t_s)
                if order.mode is not None:
                    ctl.set_mode(order.mode)
                if order.cancel_push:
                    ctl.cancel_force_profile(t_s)
                if order.endpoint_target_m is not None:
                    ctl.set_endpoint_target(order.endpoint_target_m)
                if order.equilibrium_target_m is not None:
                    ctl.set_equilibrium_target(order.equilibrium_target_m)
                if order.push is not None:
                    p = order.push
                    ctl.start_force_profile(p.direction, p.magnitude_n, p.ramp_s, p.hold_s,
                                            t_s)
            except (ComplianceError, EndpointTargetError) as exc:
                return f"{arm} arm: {exc}"
        return None


def run_trial(seed: int, spec: BucketSpec, settings=None, compliance_config=None,
              gains=None, estimator_gains=None, timeout_s: float = 150.0,
              progress=None) -> TrialLog:
    """One grasp of one bucket on the robot `seed`; returns the log (truth kept apart)."""
    import time

    from ubot5_grasp.grasp_machine import REASON_LIMITS, GraspGoal, GraspMachine
    from ubot5_grasp.ready_posture import load_ready_posture
    from ubot5_sim.simulator import SimConfig, Ubot5Simulator

    wall0 = time.monotonic()
    sim = Ubot5Simulator(SimConfig(seed=seed, initial_positions_rad=load_ready_posture()))
    try:
        base = np.array([0.0, 0.0, sim.world.base_height_m])  # base_link in the stand
        nominal = spec.nominal_center_xy_m()
        true_xy = nominal + np.asarray(spec.offset_xy_m, dtype=float)
        name = sim.spawn_bucket(spec.diameter_m, BUCKET_HEIGHT_M, spec.mass_kg, spec.friction,
                                (base[0] + true_xy[0], base[1] + true_xy[1], PEDESTAL_TOP_M))
        truth = _Truth(sim, name)
        software = _Software(sim, compliance_config, gains, estimator_gains)
        for _ in range(100):  # settle 0.2 s holding the ready posture
            sim.step(CONTROL_STEPS)
            software.control_cycle(sim.time_s)
        machine = GraspMachine(settings)
        centroid_base_z = PEDESTAL_TOP_M + BUCKET_HEIGHT_M / 2 - base[2]
        machine.start(GraspGoal(object_center_m=np.array([nominal[0], nominal[1],
                                                          centroid_base_z]),
                                object_height_m=BUCKET_HEIGHT_M), sim.time_s)
        log = TrialLog(spec=spec, records=[], outcome=None)
        keys = ("t", "phase", "bucket", "left_true", "right_true", "left_eq", "right_eq",
                "left_x", "right_x", "left_force", "right_force", "left_current",
                "right_current", "left_limit", "right_limit", "bucket_force")
        log.samples = {k: [] for k in keys}
        cycle = 0
        t_end = sim.time_s + timeout_s
        outcome = None
        while sim.time_s < t_end and outcome is None:
            sim.step(CONTROL_STEPS)
            software.control_cycle(sim.time_s)
            cycle += 1
            if cycle % MACHINE_EVERY == 0:
                software.estimate_forces(sim.time_s)
                out = machine.step(sim.time_s, software.sense())
                error = software.carry_out(sim.time_s, out.orders)
                if error is not None:
                    machine.cancel(REASON_LIMITS, error)
                if out.phase_changed:
                    log.events.append((sim.time_s, machine.phase))
                if out.record is not None:
                    log.records.append(out.record)
                    log.truth_at_record.append(truth.bucket_position_m() - base)
                if out.outcome is not None:
                    outcome = out.outcome
            if cycle % LOG_EVERY == 0:
                s = log.samples
                s["t"].append(sim.time_s)
                s["phase"].append(machine.phase)
                s["bucket"].append(truth.bucket_position_m() - base)
                force, links = truth.robot_force_on_bucket_n()
                s["bucket_force"].append(force)
                log.touching.update(links)
                for arm in ARMS:
                    s[f"{arm}_true"].append(truth.end_effector_m(arm) - base)
                    c = software.commands[arm]
                    s[f"{arm}_eq"].append(c.equilibrium_m.copy())
                    s[f"{arm}_x"].append(c.endpoint_position_m.copy())
                    s[f"{arm}_force"].append(truth.contact_force_n(arm))
                    current = c.currents_a if c.currents_a is not None else np.full(4, np.nan)
                    s[f"{arm}_current"].append(np.asarray(current, float).copy())
                    s[f"{arm}_limit"].append(np.asarray(c.current_limit_a, float).copy())
            if progress is not None and cycle % 2500 == 0:
                progress(sim.time_s, machine.phase, len(log.records))
        log.outcome = outcome
        log.wall_s = time.monotonic() - wall0
        log.samples = {k: (v if k == "phase" else np.asarray(v)) for k, v in log.samples.items()}
        return log
    finally:
        sim.close()
