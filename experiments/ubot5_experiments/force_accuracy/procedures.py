"""Sensing procedures on one arm of the in-process robot: the thesis's and the project's.

Both see only encoders and measured motor currents (the `SensedRobot`); loads come from the
fixture, whose values are used only to fit calibration gains (known loads) and to score.

- baseline (thesis 3.3): eq. 2.2 with nominal values, plain pseudo-inverse, tare immediately
  after the arm settles, no stiction routine, no calibration.
- project: readings allowed to settle before taring (thermal drift, thesis 3.3), the
  stiction routine (3.2) run at the tare and again under each load, the load torque recovered
  from the two breakaway currents through the gearbox's efficiency band
  (`MotorModel.breakaway_load`), per-joint current scale and efficiency from a calibration
  with known loads at postures other than the evaluation ones, damped pseudo-inverse.
"""

from __future__ import annotations

import numpy as np
from ubot5_description.actuators import load_actuator_table
from ubot5_driver.gain_calibration import GainCalibrationError, fit_breakaway
from ubot5_driver.motor_model import MotorModel
from ubot5_driver.stiction_routine import StictionRoutine
from ubot5_driver.tare import TareRecorder
from ubot5_force.arm_model import ArmModel, arm_joint_names
from ubot5_force.force_estimator import EstimatorConfig, ForceEstimator

from ubot5_experiments.force_accuracy.robot_harness import SensedRobot

BASELINE_SETTLE_S = 0.5   # arm at rest after the move, then tared at once
LOAD_SETTLE_S = 1.0       # the load hangs this long before it is read (baseline)
READ_WINDOW_S = 0.2       # readings averaged over this window
STICTION_RAMP_RAD_S = 0.02


class ArmSensing:
    """The procedures for one arm of one robot."""

    def __init__(self, robot: SensedRobot, arm: str, gains: dict | None = None):
        self.robot = robot
        self.arm = arm
        self.joints = arm_joint_names(arm)
        self.idx = robot.index(self.joints)
        table = load_actuator_table()
        self.model = ArmModel()
        self.nominal = MotorModel(table, joint_names=self.joints)
        self.calibrated = MotorModel(table, gains=gains, joint_names=self.joints)
        self._names = list(robot.joint_names)
        self.baseline = ForceEstimator(EstimatorConfig(method="baseline", auto_tare=False,
                                                       filter_cutoff_hz=5.0), model=self.model)
        self.project = ForceEstimator(EstimatorConfig(method="project", auto_tare=False,
                                                      filter_cutoff_hz=5.0), model=self.model,
                                      table=table, joint_gains=None)

    # Readings ---------------------------------------------------------------------------
    def mean_reading(self, seconds: float = READ_WINDOW_S) -> tuple[np.ndarray, np.ndarray]:
        """Mean positions [rad] and measured currents [A] of all joints over `seconds`."""
        q, i = [], []

        def collect(sample):
            q.append(sample.positions_rad)
            i.append(sample.currents_a)

        self.robot.run(seconds, collect)
        return np.mean(q, axis=0), np.mean(i, axis=0)

    def stiction_routine(self, timeout_s: float = 60.0):
        """Run the 3.2 routine on this arm; returns its result (breakaway currents)."""
        routine = StictionRoutine(self.joints, ramp_rate_rad_s=STICTION_RAMP_RAD_S,
                                  start_references_rad=None)

        def step(sample):
            refs = routine.update(sample.t_s, sample.positions_rad[self.idx],
                                  sample.currents_a[self.idx])
            if routine.done:
                return True
            return refs

        if not self.robot.run_until(step, timeout_s):
            raise RuntimeError(f"stiction routine on the {self.arm} arm did not finish")
        return routine.result

    def settle_for_tare(self, max_wait_s: float = 30.0):
        """Wait until the currents have settled (TareRecorder); returns the Tare."""
        recorder = TareRecorder(self.joints, self.nominal, max_wait_s=max_wait_s)
        recorder.begin(self.robot.last.t_s)
        tare = None

        def step(sample):
            nonlocal tare
            recorder.add(sample.t_s, sample.positions_rad[self.idx], sample.currents_a[self.idx])
            tare = recorder.poll()
            return tare is not None

        self.robot.run_until(step, max_wait_s + 5.0)
        return tare

    # Breakaway load torques -----------------------------------------------------------------
    def breakaway_load_nm(self, model: MotorModel) -> tuple[np.ndarray, np.ndarray, object]:
        """(load torques [N m], positions [rad] after the routine, routine result)."""
        result = self.stiction_routine()
        load = model.breakaway_load(result.high_current_a, result.low_current_a).load_nm
        q, _ = self.mean_reading(0.05)
        return load, q, result

    # Estimates --------------------------------------------------------------------------
    def _full(self, arm_values: np.ndarray) -> np.ndarray:
        values = np.zeros(len(self._names))
        values[self.idx] = arm_values
        return values

    def baseline_tare(self) -> None:
        self.robot.run(BASELINE_SETTLE_S)
        q, i = self.mean_reading()
        self.baseline.tare(self.arm, self._names, q, currents_a=i, stamp_s=self.robot.last.t_s)

    def baseline_read(self) -> np.ndarray:
        self.robot.run(LOAD_SETTLE_S)
        q, i = self.mean_reading()
        estimate = self.baseline.update(self.robot.last.t_s, self._names, q, currents_a=i)
        return estimate.force_n[_arm_row(self.arm)].copy()

    def project_tare(self) -> dict:
        tare = self.settle_for_tare()
        load, q, result = self.breakaway_load_nm(self.calibrated)
        self.project.tare(self.arm, self._names, q, torques_nm=self._full(load),
                          stamp_s=self.robot.last.t_s)
        return {"settle_wait_s": tare.settle_wait_s if tare else float("nan"),
                "settled": bool(tare and tare.settled), "stiction_s": result.duration_s}

    def project_read(self) -> np.ndarray:
        self.robot.run(0.3)
        load, q, _ = self.breakaway_load_nm(self.calibrated)
        estimate = self.project.update(self.robot.last.t_s, self._names, q,
                                       torques_nm=self._full(load))
        return estimate.force_n[_arm_row(self.arm)].copy()


def _arm_row(arm: str) -> int:
    return 0 if arm == "left" else 1


def calibrate_breakaway_gains(sensing: ArmSensing, postures_rad: list[np.ndarray],
                              force_magnitude_n: float, progress=None) -> dict:
    """Per-joint current scale and efficiency from breakaway currents at known loads.

    At each calibration posture: the routine at rest (load = model gravity torque) and under
    a known fixture force in each of the six axis directions (load = g(q) - J^T f).
    """
    loads, i_plus, i_minus = [], [], []
    directions = [np.array(d, float) for d in
                  ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))]
    total = len(postures_rad) * (len(directions) + 1)
    done = 0
    for posture in postures_rad:
        sensing.robot.move_to(sensing.joints, posture)
        for force in [np.zeros(3)] + [force_magnitude_n * d for d in directions]:
            if force.any():
                sensing.robot.fixture.apply(sensing.arm, force)
            sensing.robot.run(0.3)
            result = sensing.stiction_routine()
            q, _ = sensing.mean_reading(0.05)
            sensing.robot.fixture.clear(sensing.arm)
            sensing.model.update(sensing._names, q)
            jac = sensing.model.jacobian_base(sensing.arm)
            loads.append(sensing.model.gravity_torques_nm(sensing.arm) - jac.T @ force)
            i_plus.append(result.high_current_a)
            i_minus.append(result.low_current_a)
            done += 1
            if progress is not None:
                progress.update("calibration", done, total)
    loads, i_plus, i_minus = np.array(loads), np.array(i_plus), np.array(i_minus)
    gains, fits = {}, {}
    table = load_actuator_table().subset(sensing.joints)
    for j, joint in enumerate(sensing.joints):
        try:
            fit = fit_breakaway(loads[:, j], i_plus[:, j], i_minus[:, j],
                                float(table.torque_per_amp_nm[j]),
                                float(table.gearhead_efficiency[j]))
        except GainCalibrationError as exc:
            fits[joint] = {"error": str(exc)}
            continue
        gains[joint] = {"gain": fit.gain, "driving_gain": fit.driving_gain,
                        "current_scale": fit.current_scale, "efficiency": fit.efficiency}
        fits[joint] = {**gains[joint], "stiction_nm": fit.stiction_nm,
                       "r_squared": fit.r_squared, "residual_rms_a": fit.residual_rms_a,
                       "samples": fit.samples}
    return {"gains": gains, "fits": fits}
