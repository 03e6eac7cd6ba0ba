"""Calibrate the simulated robot's joint current-to-torque gains through its own interfaces.

Breakaway currents of the stiction routine under known fixture loads at postures off the
force-accuracy grid (Figure 2.1's slopes, plus each gearbox's efficiency), for the right
arm and, mirrored, the left; written as ubot5_driver's joint_torque_gains.yaml, which the
motor interface and the force estimator load.
"""

from __future__ import annotations

from pathlib import Path

from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress

NAME = "calibrate_gains"
DESCRIPTION = "fit per-joint current scale and efficiency from known loads (writes gains YAML)"


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    from ubot5_driver.gain_calibration import save_gains
    from ubot5_force.arm_kinematics import load_arm

    from ubot5_experiments.force_accuracy.grid import calibration_postures
    from ubot5_experiments.force_accuracy.procedures import (
        ArmSensing,
        calibrate_breakaway_gains,
    )
    from ubot5_experiments.force_accuracy.robot_harness import SensedRobot

    fits = {}
    for arm in ("left", "right"):
        robot = SensedRobot(options.seed)
        try:
            result = calibrate_breakaway_gains(
                ArmSensing(robot, arm), calibration_postures(load_arm(arm), 3 if options.quick
                                                             else 5), 6.0, progress)
        finally:
            robot.close()
        failed = {j: f["error"] for j, f in result["fits"].items() if "error" in f}
        if failed:
            raise RuntimeError(f"calibration failed: {failed}")
        fits.update(result["fits"])
    out = Path(options.plots_dir) / "joint_torque_gains.yaml"
    save_gains(out, fits, produced_by=f"scripts/experiment calibrate_gains --seed {options.seed}")
    rows = [(j, f["current_scale"], f["efficiency"], f["gain"], f["stiction_nm"],
             f["r_squared"], f["samples"]) for j, f in sorted(fits.items())]
    return ExperimentResult(
        metrics={"joints": fits}, artifacts=[out],
        table_header=("joint", "current scale", "efficiency", "gain (x eq. 2.2)",
                      "stiction [N m]", "R^2", "samples"), table_rows=rows,
        notes=[f"to use it: cp {out} ros2_ws/src/ubot5_driver/config/joint_torque_gains.yaml"
               " && scripts/setup.sh"])
