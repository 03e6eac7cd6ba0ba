"""Per-step cost of the hardware model for all joints (not a test: run it by hand).

    PYTHONPATH=ros2_ws/src/ubot5_description:ros2_ws/src/ubot5_sim \
        .venv/bin/python ros2_ws/src/ubot5_sim/test/bench_hardware_model.py
"""

from __future__ import annotations

import timeit

import numpy as np
from ubot5_description.actuators import load_actuator_table
from ubot5_sim.current_sensing import CurrentSenseBank
from ubot5_sim.friction import transmission_torques
from ubot5_sim.hardware_truth import draw_hardware_truth
from ubot5_sim.servo import MotorServo

DT_S = 1.0 / 2000.0
STEPS = 20000


def main() -> None:
    table = load_actuator_table()
    truth = draw_hardware_truth(0, table)
    sensing = CurrentSenseBank(truth, table, np.random.default_rng(1))
    servo = MotorServo(table)
    n = len(table.joint_names)
    servo.hold(np.arange(n), np.zeros(n))
    servo.set_velocity([0, 1], [0.5, -0.5])
    rng = np.random.default_rng(2)
    q = rng.normal(0.0, 0.01, n)
    qd = rng.normal(0.0, 0.05, n)
    torque_per_amp = table.torque_per_amp_nm
    current = servo.current_command(q, qd)

    def servo_step():
        return servo.current_command(q, qd)

    def friction_step():
        return transmission_torques(torque_per_amp * current, qd, truth.efficiency_true,
                                    truth.stiction_nm, truth.coulomb_nm,
                                    truth.viscous_nm_s_per_rad)

    def thermal_step():
        sensing.update_thermal(current, DT_S)

    def read_step():
        return sensing.read(current)

    def whole_step():
        i = servo.current_command(q, qd)
        transmission_torques(torque_per_amp * i, qd, truth.efficiency_true, truth.stiction_nm,
                             truth.coulomb_nm, truth.viscous_nm_s_per_rad)
        sensing.update_thermal(i, DT_S)
        sensing.read(i)

    print(f"{n} joints, {STEPS} calls each, best of 5 [us per call]")
    for name, fn in [("current_command", servo_step), ("transmission_torques", friction_step),
                     ("update_thermal", thermal_step), ("read", read_step),
                     ("all four (one physics step)", whole_step)]:
        best = min(timeit.repeat(fn, number=STEPS, repeat=5)) / STEPS * 1e6
        print(f"  {name:30s} {best:6.2f}")


if __name__ == "__main__":
    main()
