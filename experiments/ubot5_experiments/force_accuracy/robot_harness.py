"""The simulated robot in-process, seen only through what the robot's software may see.

`SensedRobot` steps the simulator core and hands out encoder positions and measured motor
currents; the fixture force and the simulator's truth are kept apart in `Fixture`, which only
the experiment's scoring touches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ubot5_driver.posture_sequence import Posture, PostureSequence
from ubot5_sim.simulator import SimConfig, Ubot5Simulator

CHUNK_STEPS = 4  # one sensor sample every 4 physics steps: 500 Hz at 2 kHz physics


@dataclass
class Sample:
    """One 500 Hz sensor sample: time [s], positions [rad], velocities [rad/s], currents [A]."""

    t_s: float
    positions_rad: np.ndarray
    velocities_rad_s: np.ndarray
    currents_a: np.ndarray


class Fixture:
    """The string-and-weights rig (simulator fixture): evaluation only."""

    def __init__(self, sim: Ubot5Simulator):
        self._sim = sim

    def apply(self, arm: str, force_base_n: np.ndarray) -> None:
        self._sim.apply_endpoint_force(arm, force_base_n, frame="base_link")

    def clear(self, arm: str) -> None:
        self._sim.clear_endpoint_force(arm)


class SensedRobot:
    """Steps the simulator; exposes encoders, measured currents and position commands."""

    def __init__(self, seed: int):
        self._sim = Ubot5Simulator(SimConfig(seed=seed))
        self.fixture = Fixture(self._sim)
        self.joint_names = self._sim.joint_names
        self.sample_period_s = CHUNK_STEPS * self._sim.dt_s
        self.last = self._sample()

    def _sample(self) -> Sample:
        q, qd = self._sim.joint_state()
        return Sample(self._sim.time_s, q, qd, self._sim.measured_currents_a())

    def index(self, joint_names) -> list[int]:
        return [self.joint_names.index(n) for n in joint_names]

    def run(self, seconds: float, callback=None) -> Sample:
        """Advance `seconds` [s]; `callback(sample)` after every 500 Hz sample.

        A callback may return {joint: position} to command positions for the next samples.
        """
        for _ in range(max(1, int(round(seconds / self.sample_period_s)))):
            self._sim.step(CHUNK_STEPS)
            self.last = self._sample()
            if callback is not None:
                command = callback(self.last)
                if command:
                    self.command_positions(command)
        return self.last

    def run_until(self, callback, timeout_s: float) -> bool:
        """Advance until `callback(sample)` is True (commands as in `run`); False on timeout."""
        for _ in range(int(timeout_s / self.sample_period_s)):
            self._sim.step(CHUNK_STEPS)
            self.last = self._sample()
            result = callback(self.last)
            if result is True:
                return True
            if isinstance(result, dict) and result:
                self.command_positions(result)
        return False

    def command_positions(self, positions_by_joint: dict) -> None:
        self._sim.command_positions(list(positions_by_joint), list(positions_by_joint.values()))

    def move_to(self, joint_names, target_rad, duration_s: float = 2.0,
                settle_s: float = 0.5) -> Sample:
        """Minimum-jerk move of the named joints to `target_rad`, then `settle_s` at rest."""
        idx = self.index(joint_names)
        sequence = PostureSequence(joint_names, self.last.positions_rad[idx],
                                   [Posture("target", np.asarray(target_rad, float), duration_s)])
        start = self.last.t_s

        def follow(sample: Sample):
            q, qd, _ = sequence.sample(sample.t_s - start)
            self._sim.command_positions(joint_names, q, qd)

        self.run(duration_s, follow)
        return self.run(settle_s)

    def close(self) -> None:
        self._sim.close()
