"""The balancing grasp's self-placement step (issue 8), between the harness and the grasp
machine: the robot stands clear of the pedestal, the grasp machine's first probe gives the
object's centre (the mean of its two contacts: `center_from_lateral_probe`), the machine is
cancelled (the arms let go and open), the robot drives in or out by wheel odometry under the
balance controller until the estimated centre is `target_ahead_m` ahead of the axle (level),
and the grasp starts again with that centre as its goal, corrected by the odometry (the
centre is kept in the odometry's floor-fixed level frame). The core (centre, distance,
odometry, drive) is ubot5_grasp.self_placement; only the robot's own sensing is used.

Stages: "probe" (the machine's first probe), "release" (cancelled, letting go), "open" (the
hands to the first probe's wide starts, endpoint mode), "drive", then "grasp" (the harness's
normal grasp with a new machine, also when the centre was within tolerance and the robot did
not drive). A first probe whose contacts are implausible goes on as the grasp.
"""

from __future__ import annotations

import dataclasses

import numpy as np

OPEN_TOLERANCE_M = 0.015
OPEN_TIMEOUT_S = 4.0


class Placement:
    """The stages before the grasp proper. `frames` maps points between the grasp machine's
    frame, the odometry's floor-fixed level frame ("world", `center_xy_m`) and the level
    frame at the axle now (`machine_to_world`, `world_to_machine`, `world_to_level`)."""

    def __init__(self, settings, odometry, frames, half_width_m: float):
        self.settings = settings
        self.odometry = odometry
        self.frames = frames
        self.half_width_m = half_width_m
        self.stage = "probe"
        self.drive = None
        self.center_xy_m = None
        self.distance_m = 0.0
        self.skipped = ""  # why the robot did not move ("" when it did)
        self._t_stage = 0.0
        self._targets = {}
        self._drive_start_x = 0.0
        self.travelled_m = None
        self.drive_timed_out = False
        self.times = {}  # stage -> start time [s]

    def label(self, machine_phase: str) -> str:
        """The samples' phase name: the machine's during the grasp, "place_..." before."""
        if self.stage == "grasp":
            return machine_phase
        if self.stage in ("probe", "release"):
            return f"place_{machine_phase}"
        return f"place_{self.stage}"

    def _enter(self, stage: str, t_s: float) -> None:
        self.stage = stage
        self._t_stage = t_s
        self.times[stage] = t_s

    def watch(self, t_s: float, out, machine, plane_z_m: float):
        """After a machine step in the stages "probe"/"release": decides on the first record,
        swallows the cancelled machine's outcome; `plane_z_m`: the grasp plane, world.
        Returns the step output the harness should carry out (orders blanked when the
        machine was just cancelled)."""
        from ubot5_grasp.grasp_machine import ArmOrder
        from ubot5_grasp.self_placement import (
            PlacementError,
            center_from_lateral_probe,
            drive_distance_m,
        )

        if self.stage == "probe" and out.record is not None:
            record = out.record
            try:
                left, right = (self.frames.machine_to_world(c.end_effector_m)
                               for c in record.contacts)
                center = center_from_lateral_probe(left, right, self.settings)
                distance = drive_distance_m(
                    self.frames.world_to_level(np.array([*center, plane_z_m])), self.settings)
            except PlacementError as exc:
                self.skipped = str(exc)
                self._enter("grasp", t_s)
                return out
            self.center_xy_m, self.distance_m = center, distance
            if distance == 0.0:
                self.skipped = "within tolerance"
            # The grasp starts over from the estimated centre either way: the first probe's
            # own normals (which the machine would plan its next probe by) are unreliable.
            machine.cancel()
            self._enter("release", t_s)
            return dataclasses.replace(out, orders={arm: ArmOrder() for arm in out.orders})
        if self.stage == "release" and out.outcome is not None:
            self._enter("open", t_s)
            return dataclasses.replace(out, outcome=None)
        return out

    def step(self, t_s: float, sense: dict, plane_z_m: float):
        """The stages "open" and "drive" (the machine is done). Returns (orders or None,
        True once placed)."""
        from ubot5_grasp.grasp_machine import ArmOrder
        from ubot5_grasp.self_placement import OdometryDrive, drive_distance_m

        if self.stage == "open":
            if not self._targets:
                c = self.frames.world_to_machine(np.array([*self.center_xy_m, plane_z_m]))
                self._targets = {arm: c + np.array([0.0, sign * self.half_width_m, 0.0])
                                 for arm, sign in (("left", 1.0), ("right", -1.0))}
                return {arm: ArmOrder(mode="endpoint", endpoint_target_m=target)
                        for arm, target in self._targets.items()}, False
            errors = [float(np.linalg.norm(sense[a].endpoint_m - t))
                      for a, t in self._targets.items()]
            if max(errors) <= OPEN_TOLERANCE_M or t_s - self._t_stage > OPEN_TIMEOUT_S:
                if self.distance_m == 0.0:  # no need to move: the grasp from here
                    self.travelled_m = 0.0
                    self._enter("grasp", t_s)
                    return None, True
                self._enter("drive", t_s)
                self._drive_start_x = self.odometry.pose()[0]
                # Again from where the robot stands now (it rolled while letting go).
                self.distance_m = drive_distance_m(
                    self.frames.world_to_level(np.array([*self.center_xy_m, plane_z_m])),
                    self.settings)
                self.drive = OdometryDrive(self.distance_m, t_s, self.settings)
            return None, False
        if self.stage == "drive" and self.drive.done:
            self.travelled_m = self.odometry.pose()[0] - self._drive_start_x
            self.drive_timed_out = self.drive.timed_out
            self.drive = None
            self._enter("grasp", t_s)
            return None, True
        return None, False

    def drive_speed(self, t_s: float) -> float:
        """The twist's linear speed while driving [m/s]."""
        return self.drive.speed(t_s, self.odometry.pose()[0] - self._drive_start_x)

    def summary(self) -> dict:
        return {"distance_m": self.distance_m, "skipped": self.skipped,
                "center_xy_m": (None if self.center_xy_m is None
                                else [float(v) for v in self.center_xy_m]),
                "travelled_m": self.travelled_m, "drive_timed_out": self.drive_timed_out,
                "times": dict(self.times)}
