"""In-process closed loop of a balancing uBot-5: the simulator core in balance mode stepped at
2 kHz and the balance controller core at 500 Hz, as the nodes run them over DDS.

The controller sees only what the robot's software would (IMU readings, encoders, the
nominal wheel-motor values); the truth (`true_pitch_rad`, `base_pose`, fixture forces) is
for scoring and for the experiment's fixtures. Arm position commands go straight to the
simulated servos (as the posture player would send them).
"""

from __future__ import annotations

import math

import numpy as np
from ubot5_driver.balance_controller import (
    BalanceConfig,
    BalanceController,
    BalanceOutput,
    WheelState,
)
from ubot5_driver.balance_model import WHEEL_JOINTS, BalanceModel
from ubot5_sim.simulator import SimConfig, Ubot5Simulator

CONTROL_RATE_HZ = 500.0
POSTURE_RATE_HZ = 20.0
TRUE_FALL_PITCH_RAD = math.radians(40.0)  # beyond this the robot is on the floor


def pitch_from_quaternion(orientation_xyzw) -> float:
    """Pitch [rad] (rotation about y, REP 103) of an (x, y, z, w) orientation."""
    x, y, z, w = orientation_xyzw
    return math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))


class BalancingRobot:
    """One simulated robot, balancing; `period()` advances one control period (2 ms)."""

    def __init__(self, seed: int, config: BalanceConfig | None = None,
                 model: BalanceModel | None = None, physics_rate_hz: float = 2000.0,
                 initial_positions_rad: dict | None = None):
        self.sim = Ubot5Simulator(SimConfig(mode="balance", seed=seed,
                                            physics_rate_hz=physics_rate_hz,
                                            initial_positions_rad=dict(
                                                initial_positions_rad or {})))
        self.model = model or BalanceModel()
        wheels = self.sim.table.subset(WHEEL_JOINTS)
        self.controller = BalanceController(self.model, wheels.torque_per_amp_nm,
                                            wheels.gearhead_efficiency, config)
        self._wheel_idx = [self.sim.joint_names.index(n) for n in WHEEL_JOINTS]
        self._posture_names = [n for n in self.sim.joint_names if n not in WHEEL_JOINTS]
        self._posture_idx = [self.sim.joint_names.index(n) for n in self._posture_names]
        self._steps_per_period = round(self.sim.config.physics_rate_hz / CONTROL_RATE_HZ)
        self._periods_per_posture = round(CONTROL_RATE_HZ / POSTURE_RATE_HZ)
        self.periods = 0
        self.last: BalanceOutput | None = None
        self.last_imu = None  # the IMU reading the controller got last

    @property
    def time_s(self) -> float:
        return self.sim.time_s

    def period(self, each_physics_step=None) -> BalanceOutput:
        """Sensors -> controller -> wheel currents -> 4 physics steps (calling
        `each_physics_step()` after each, if given)."""
        q, qd = self.sim.joint_state()
        if self.periods % self._periods_per_posture == 0:
            self.controller.set_posture(dict(zip(self._posture_names, q[self._posture_idx])))
        imu = self.sim.imu_reading()
        self.last_imu = imu
        w = self._wheel_idx
        out = self.controller.step(imu.angular_velocity_rad_s, imu.linear_acceleration_m_s2,
                                   WheelState((q[w[0]], q[w[1]]), (qd[w[0]], qd[w[1]])))
        self.sim.command_currents(WHEEL_JOINTS, out.currents_a)
        if each_physics_step is None:
            self.sim.step(self._steps_per_period)
        else:
            for _ in range(self._steps_per_period):
                self.sim.step(1)
                each_physics_step()
        self.periods += 1
        self.last = out
        return out

    def run(self, seconds: float, twist=None, each=None) -> bool:
        """Control periods for `seconds` [s], re-sending `twist` (linear, angular) if given and
        calling `each(robot)` after every period. False when the robot fell (either the
        controller declared it or the truth shows it on the floor)."""
        for _ in range(round(seconds * CONTROL_RATE_HZ)):
            if twist is not None:
                self.controller.command_twist(*twist)
            out = self.period()
            if each is not None:
                each(self)
            if out.fallen or self.truly_fallen():
                return False
        return True

    def command_arms(self, positions_rad: dict[str, float]) -> None:
        names = list(positions_rad)
        self.sim.command_positions(names, [positions_rad[n] for n in names])

    # Truth (scoring only) -----------------------------------------------------------------
    def true_pitch_rad(self) -> float:
        return pitch_from_quaternion(self.sim.world.base_pose()[1])

    def base_position_m(self) -> np.ndarray:
        return self.sim.world.base_pose()[0]

    def base_yaw_rad(self) -> float:
        x, y, z, w = self.sim.world.base_pose()[1]
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    def true_equilibrium_pitch_rad(self) -> float:
        """The posture's equilibrium (centre of mass above the axle) from the description the
        simulator runs (scoring only: the controller derives its own)."""
        q, _ = self.sim.joint_state()
        return self.model.parameters(
            dict(zip(self._posture_names, q[self._posture_idx]))).equilibrium_pitch_rad

    def truly_fallen(self) -> bool:
        return abs(self.true_pitch_rad()) > TRUE_FALL_PITCH_RAD

    def close(self) -> None:
        self.sim.close()
