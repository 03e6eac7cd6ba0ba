"""One grasp trial while balancing (issue 8): the simulator core in `balance` mode with a bucket
on a pedestal, the balance controller core (`BalancingRobot`, IMU and encoders in, wheel
currents out), both arms' compliance controller cores, the force estimator core and the grasp
state machine, as in `grasp_harness` (the stand-mode trial, whose classes this reuses).

Geometry (`pedestal_clearance_m`, default `PEDESTAL_CLEARANCE_M` = 8 cm): a balancing robot
chooses where it stands. It stands with its torso's front 8 cm from the bucket's pedestal
when the bucket is where the goal says (the drawn offsets move it up to 3 cm either way);
the stand experiment's geometry leaves 3 cm, less than the base's drift while probing and
its forward roll in the lift.

What the robot's software does in addition to the stand-mode grasp, from its own sensors:
- the base's tilt from the IMU (ubot5_force `ImuGravity`, wheel-encoder acceleration
  removed) gives gravity in base axes to the force estimator and the compliance controllers
  (`gravity_from_tilt`), and the goal's object centre (given level, as an operator would)
  in the tilting base frame;
- the balance controller holds its position and heading (no twist commanded: its LQR and
  integral keep the axle at its reference while the probes push; `hold_config`, whose yaw
  tolerance `hold_yaw_tolerance_rad` keeps a probe pressing on the object's side from turning
  the base);
- `load_model="payload"` (default): from the start of the lift on, the weight the hands
  took up since (the compliance springs' vertical forces, gravity-aligned; ubot5_driver
  `PayloadEstimator`, low-passed at 0.3 s) is a point mass at the hands in the balance
  controller's pendulum (`BalanceController.set_payload`): the equilibrium and the gains
  include the held object, so the robot leans back as the weight comes on;
- tethered phases: while the hands squeeze and lift an object that still stands on its
  pedestal, the robot is tied to the pedestal through its arms' springs. The position
  integral is frozen from the squeeze until the hold: an integral winding up against the
  tether stored wheel torque that threw the robot forward at lift-off. (Moving the position
  reference to the axle there, `hold_position_here`, was tried: the step set the tethered
  robot oscillating.)
- `carry_tuning`: from the squeeze on the balance controller runs its driving tuning
  (`carry_config`) instead of the position hold that probing needs: the hold's stiff
  position loop saturated the wheels at lift-off and went unstable;
- `back_off`: as the lift begins the base backs off `BACK_OFF_M` (a twist command), away
  from the pedestal;
- `lift_speed_tolerance_m_s`: in the lift and the hold the carry tuning's speed weight is
  tightened (`lift_config`): the base is to stand while the weight comes on, so it leans
  back under it with less forward roll toward the pedestal;
- with `GraspSettings.squeeze_delay_s` > 0 (measured, not the default): before the squeeze
  the robot rolls back by the wheel odometry to where the grasp began, the hands held where
  they are on the floor (`SQUEEZE_WAIT`): the probing drift is what the lift's forward roll
  adds to;
- `level_frame` (default on): from the squeeze on, the grasp machine sees and commands the
  hands in the base frame as it was tilted when the squeeze began, kept level with the
  IMU's tilt (its equilibrium targets re-sent every step, rotated): a base leaning back no
  longer raises the hands against an object still on its pedestal (which fed the leaning
  back: more spring force, more sensed load, more lean), the lift is measured against
  gravity, and the held object stays where the machine put it while the base pitches;
- the lift takes the weight up slower than in the stand (`BALANCE_TAKEUP_SPEED_M_S` until
  the hands rose 5 mm, then the stand's speed, which takes the bucket clear of the pedestal
  before it swings back onto it);
- `load_model="given"`: as "payload", but the mass is the object's as the operator gives it
  (`given_mass_kg`, with its centre and height), ramped in over `GIVEN_MASS_RAMP_S` from the
  lift's start; the position is still the hands' (the payload estimator's);
- `load_model="observed"` (measured, not the default): as "given", but the mass is the moment
  the balance controller's load observer (`BalanceOutput.load_moment_nm`, from the robot's
  motion alone) reads beyond its reading when the squeeze began, over g and the hands'
  level distance ahead of the axle, capped at the given mass (`OBSERVED_MAX_MASS_KG`
  without one): the lean follows the load the body feels instead of a time ramp;
- `load_model="feedforward"` (the earlier attempt): from the start of the lift on, the
  change of the sensed hand forces since the lift began, rotated into the gravity-aligned
  frame, with the end-effector positions, gives the horizontal force and the moment about
  the axle that `BalanceController.set_load_feedforward` turns into the static lean and
  wheel torque the object's weight needs (low-passed at 1 s). The hand forces
  (`load_source`): "spring" (default), the compliance controllers' own spring and profile
  forces (encoders and the commanded springs: what the arms apply, quasi-statically minus
  the force on the hands); "estimator", the current-based force estimator (filtered). The
  latter is measured and documented, not used: under the squeeze it reads 50-60 N inward
  and +15-19 N upward on hands that carry a 1.88 kg bucket (gearbox efficiency band and
  stiction at twice the rated currents; the stand-mode grasp uses it for force normals
  only), and fed forward it tips the robot over. `load_model="off"`: neither.

- `placement` (default on, `grasp_placement.Placement`): the self-placement before the grasp
  (first probe, centre from its contacts, drive by the wheel odometry, then a new grasp);
  `reach_limit` (on): the machine's targets beyond an arm's reach pulled onto it;
  `world_frame` (off; tried): the machine in the odometry's floor-fixed level frame while
  probing; `station_keeping` (off; tried): the axle driven back by odometry from the lift on
  instead of the back-off twist. Results of each in the README.

Truth (scoring only): the bucket, the end-effectors and the base's drift are recorded in the
world axes relative to the axle's position when the grasp started; the bucket centre at each
probe is also given in the true base frame for the normal errors.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from ubot5_driver.balance_model import GRAVITY_M_S2
from ubot5_sim.pybullet_world import BUCKET_PEDESTAL_MARGIN_M

from ubot5_experiments.grasp_harness import (
    ARMS,
    BUCKET_GAP_M,
    BUCKET_HEIGHT_M,
    LOG_EVERY,
    MACHINE_EVERY,
    PEDESTAL_TOP_M,
    BucketSpec,
    TrialLog,
    _Software,
    _Truth,
)

SETTLE_S = 2.0  # balancing in the ready posture before the bucket appears
GRAVITY_UPDATE_RAD = 0.002  # re-evaluate the models' gravity beyond this tilt change
LOAD_PHASES = ("lift", "hold", "holding")  # the sensed load is used in these phases
TETHERED_PHASES = ("squeeze", "lift")  # the integral is frozen in these phases
# The grasp machine works in the level frame (see `_TiltedSoftware.level_frame`) from the
# squeeze on, while it holds the object.
LEVEL_PHASES = ("squeeze", "lift", "hold", "holding", "set_down")
LOAD_MODELS = ("payload", "given", "observed", "feedforward", "off")
# The harness's name for the squeeze phase's first `squeeze_delay_s`: not tethered, not
# carrying, the position hold on; the axle driven back to where the grasp began (the wheel
# odometry's distance at the wait's start, at RETURN_SPEED_M_S: slow, since a balancing base
# first rolls forward to lean back; the LQR's position reference moves back by as much) while
# each hand's equilibrium stays where it was on the floor (`hold_world_targets`), so the
# hands do not drag along the object.
SQUEEZE_WAIT = "squeeze_wait"
# `load_model="observed"`: the mass in the balance model, from the lift on, is the moment the
# controller's load observer reads beyond its reading when the squeeze began, over g and the
# hands' level distance ahead of the axle (capped at the given mass if one is given, else
# at OBSERVED_MAX_MASS_KG).
OBSERVED_MAX_MASS_KG = 5.0
# `load_model="given"`: the object's mass as the operator gives it (with its centre and
# height), ramped into the balance model over this long from the lift's start [s]: the
# springs' payload estimate reads ~0.2 kg when the bucket leaves its pedestal (the arms'
# joint friction carries the weight unsensed), so the lean back comes ~1.3 s late.
GIVEN_MASS_RAMP_S = 1.0
BALANCE_TAKEUP_SPEED_M_S = 0.01  # until the bucket left the pedestal; the stand: 0.05 m/s
BALANCE_LIFT_SPEED_M_S = 0.05  # then the stand's
BALANCE_LIFT_TIMEOUT_S = 20.0
# The probing ends (the squeeze begins) when epsilon falls below this: 0.1 is contacts
# within 37 deg of antipodal (epsilon = sin^2(deviation / 2)), each squeeze force 18 deg off
# its normal: 0.33 of the normal force tangential in the grasp plane, with the weight's
# share (the standard bucket's 9.2 N a hand at the 20 N squeeze, 0.46) 0.57 of it in all,
# inside a friction cone of 0.8 (and of 0.6). A first lateral probe of a bucket within 3 cm
# of where the goal says meets it within 2 asin(0.03 / 0.10) = 34 deg of antipodal. The
# stand's 0.006 (9 deg) costs a balancing robot more probes, and each one rocks and drifts
# it (its normal estimates came out 7-40 deg off).
BALANCE_RESIDUAL_THRESHOLD = 0.1
# The squeeze [N] (the stand: 18 N): the base's rocking in the lift dips the normal force
# (24 -> 12 N measured at 18 N), so more than the stand's; but the squeezing shoulder's pan
# motor runs at its current limit from the squeeze on and the thermal limit derates it
# through the hold (2.8 -> 1.4-1.6 A at 24 N: the squeeze decays, the bucket slides), and
# 20 N heats it (20 / 24)^2 = 0.69 as fast: 17 / 20 and 13 / 20 on robots 0 / 1 against
# 16 / 20 and 10 / 20 at 24 N (see the README). And the lift [m] (the stand: 0.07 m): the
# bucket settles 1.2-2.6 cm in the hands while the base leans back to take its weight, so
# the hands rise 9 cm for the bucket's 5.
BALANCE_SQUEEZE_FORCE_N = 20.0
BALANCE_LIFT_HEIGHT_M = 0.09
PAYLOAD_TIME_CONSTANT_S = 0.3
CARRY_PHASES = ("squeeze", "lift", "hold", "holding", "set_down")
# As the lift begins the base backs off this far from the pedestal (a twist command): the
# lift-off throws it forward by a few cm.
BACK_OFF_M = 0.03
RETURN_SPEED_M_S = 0.01
BACK_OFF_SPEED_M_S = 0.03
# `station_keeping`: from the lift on the axle is driven back to BACK_OFF_M behind where it
# stood when the lift began, by the wheel odometry (a twist command proportional to the
# error): the lift-off throws the robot forward and the carry tuning's soft position loop
# alone brings it back only slowly (instead of the fixed back-off twist).
STATION_GAIN_1_S = 1.0
STATION_SPEED_M_S = 0.05
# Where the balancing robot stands: its torso's front this far from the pedestal [m] when the
# bucket is where the goal says (the drawn offsets move the true bucket up to 3 cm either
# way). The stand's geometry leaves 3 cm (`STAND_PEDESTAL_CLEARANCE_M`), less than a
# balancing robot's drift while probing; the bucket's centre then lies 5 cm farther out,
# within the arms' reach (see the README's grasp-while-balancing part). 8 cm, not 7: the
# chassis front meets the pedestal when the axle's drift at the lift's forward-roll peak
# exceeds this plus the bucket's x offset, and with the heading held while probing
# (`HOLD_YAW_TOLERANCE_RAD`) that peak reached 4.3-7.7 cm on the pedestal trials at 7 cm.
STAND_PEDESTAL_CLEARANCE_M = BUCKET_GAP_M - BUCKET_PEDESTAL_MARGIN_M
PEDESTAL_CLEARANCE_M = 0.08
# While probing, this fraction of the sensed load on the hands (the compliance springs'
# forces, gravity-aligned; `_TiltedSoftware.load`) is fed forward to the balance controller
# as a known disturbance (`set_load_feedforward`), low-passed at PROBE_LOAD_TIME_CONSTANT_S:
# the robot leans against a probe's push as it starts instead of first rolling until its
# position loop finds the lean, and stops leaning when the hands let go. Not all of it:
# against a fixed object the lean itself moves the hands and changes the springs' force
# (loop gain about 0.9 for the whole load, see the README).
PROBE_FEEDFORWARD = 0.0
PROBE_LOAD_TIME_CONSTANT_S = 0.3
# From the squeeze on, each arm's null space (the 4-joint arm's elbow swing about the
# shoulder-wrist line) is held by a joint spring toward the posture at the last phase change
# (squeeze, lift, hold, ...: `ArmComplianceController.hold_null_posture`, re-taken at each)
# [N m/rad]: left to friction (compensated at
# 0.9 of it), the swing let the end-effector spheres roll up the bucket's sides under its
# weight as the base leant back in the lift (3.8 cm on trial 0's left arm).
NULL_SPACE_HOLD_NM_PER_RAD = 1.0
# With `reach_limit` the machine's targets beyond an arm's reach are pulled this far inside
# the controller's workspace shell (which already keeps its own margin) [m].
REACH_MARGIN_M = 0.005


def _observed_mass_kg(moment_nm: float, hands_level_m, max_mass_kg: float) -> float:
    """The mass [kg] whose weight at the hands (level, ahead of the axle [m]) has the
    observed moment about the axle [N m], within [0, max_mass_kg]; 0 with the hands within
    5 cm of the axle (no lever to tell a weight by)."""
    lever = float(hands_level_m[0])
    if lever < 0.05:
        return 0.0
    return float(np.clip(moment_nm / (GRAVITY_M_S2 * lever), 0.0, max_mass_kg))


def goal_center_xy_m(spec: BucketSpec, pedestal_clearance_m: float) -> np.ndarray:
    """Where the goal says the bucket is (base frame x, y) [m] when the robot stands with
    its torso `pedestal_clearance_m` from the bucket's pedestal."""
    if not (np.isfinite(pedestal_clearance_m) and pedestal_clearance_m > 0.0):
        raise ValueError(f"pedestal clearance must be > 0 m, got {pedestal_clearance_m!r}")
    return spec.nominal_center_xy_m() + np.array(
        [pedestal_clearance_m - STAND_PEDESTAL_CLEARANCE_M, 0.0])


def carry_config(position_tolerance_m: float | None = None):
    """The balance controller's tuning from the squeeze on: the driving tuning (LQR position
    tolerances 0.3 m / 0.3 m s), whose soft position loop does not saturate the wheels
    against the tether and at lift-off the way the position hold does; optionally with a
    tighter position tolerance [m]."""
    from ubot5_driver.balance_controller import BalanceConfig

    if position_tolerance_m is None:
        return BalanceConfig()
    return BalanceConfig(position_tolerance_m=position_tolerance_m)
# The fed-forward load is low-passed: the hands' springs deflect when the base pitches, so
# an unfiltered load closes a fast positive loop (lean -> deflection -> load -> lean).
LOAD_TIME_CONSTANT_S = 1.0


def lift_config(position_tolerance_m: float | None = None,
                speed_tolerance_m_s: float | None = None):
    """The balance controller's tuning in the lift and the hold: the carry tuning
    (`carry_config`) with the LQR's speed tolerance tightened from 0.3 m/s to
    `speed_tolerance_m_s` [m/s] (default `LIFT_SPEED_TOLERANCE_M_S`): the weight arrives as a
    step (the arms' joint friction hands it over within ~0.1 s of the lift's start) and the
    body must lean back under it; with the speed weighted the lean comes with less forward
    roll of the axle."""
    speed = LIFT_SPEED_TOLERANCE_M_S if speed_tolerance_m_s is None else speed_tolerance_m_s
    if not (np.isfinite(speed) and speed > 0.0):
        raise ValueError(f"lift speed tolerance must be > 0 m/s, got {speed!r}")
    return dataclasses.replace(carry_config(position_tolerance_m), speed_tolerance_m_s=speed)


def hold_config(yaw_tolerance_rad: float | None = None):
    """The balance controller holding its position for a grasp: the LQR's position and
    position-integral tolerances tightened from 0.3 m / 0.3 m s (driving) to a few cm, and its
    yaw tolerance from 0.2 rad to `yaw_tolerance_rad` (default `HOLD_YAW_TOLERANCE_RAD`): a
    probe pressing on the object's side is a yaw torque on the base, and a base turning under
    it carries the pressed end-effector on in the base frame, so the probe never sees it
    stop."""
    from ubot5_driver.balance_controller import BalanceConfig

    yaw = HOLD_YAW_TOLERANCE_RAD if yaw_tolerance_rad is None else yaw_tolerance_rad
    if not (np.isfinite(yaw) and yaw > 0.0):
        raise ValueError(f"hold yaw tolerance must be > 0 rad, got {yaw!r}")
    return BalanceConfig(position_tolerance_m=HOLD_POSITION_TOLERANCE_M,
                         position_integral_tolerance_m_s=HOLD_INTEGRAL_TOLERANCE_M_S,
                         yaw_tolerance_rad=yaw)


HOLD_POSITION_TOLERANCE_M = 0.03
HOLD_INTEGRAL_TOLERANCE_M_S = 0.03
# The LQR's yaw tolerance while the robot holds its place for a grasp [rad] (driving: 0.2).
HOLD_YAW_TOLERANCE_RAD = 0.02
# The LQR's speed tolerance in the lift and the hold [m/s] (`lift_config`; driving: 0.3 m/s):
# robot seed 1's lift rolled 1.1-5.0 cm forward (2.0-6.1 cm on 14 trials without; README).
LIFT_SPEED_TOLERANCE_M_S = 0.02
LIFT_TUNED_PHASES = ("lift", "hold")


@dataclass
class BalanceTrialLog(TrialLog):
    fell: bool = False
    fall_time_s: float | None = None
    # 50 Hz: "drift" (3,), "pitch" true [rad], "equilibrium" the controller's [rad],
    # "lean_ff" [rad], "payload_kg", "currents" (2,) wheel [A], "saturated",
    # "pedestal_force" the robot's contact force on the pedestal (truth) [N], "load_moment"
    # the balance controller's observed external moment about the axle [N m], "load_force"
    # its observed forward force [N], "position_error" its x - x_ref [m]
    base: dict = field(default_factory=dict)
    placement: dict = field(default_factory=dict)  # `grasp_placement.Placement.summary()`


def balance_settings(settings=None, residual_threshold: float = BALANCE_RESIDUAL_THRESHOLD):
    """The grasp machine's settings for the balancing robot: the stand's, squeezing at a
    larger wrench residual (`BALANCE_RESIDUAL_THRESHOLD`) and harder, taking the weight up
    slower and lifting higher (see the constants)."""
    from ubot5_grasp.grasp_settings import GraspSettings

    return dataclasses.replace(settings or GraspSettings(), lift_speed_m_s=BALANCE_LIFT_SPEED_M_S,
                               lift_takeup_speed_m_s=BALANCE_TAKEUP_SPEED_M_S,
                               lift_timeout_s=BALANCE_LIFT_TIMEOUT_S,
                               residual_threshold=residual_threshold,
                               squeeze_force_n=BALANCE_SQUEEZE_FORCE_N,
                               lift_height_m=BALANCE_LIFT_HEIGHT_M)


def _rotation_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class _TiltedSoftware(_Software):
    """The stand-mode software plus the base's tilt from the IMU."""

    def __init__(self, sim, compliance_config, gains, estimator_gains, wheel_radius_m,
                 gravity_from_tilt: bool, wheel_separation_m: float = 0.38):
        from ubot5_force.imu_gravity import ImuGravity
        from ubot5_force.tilt_estimator import TiltEstimator
        from ubot5_grasp.self_placement import WheelOdometry

        super().__init__(sim, compliance_config, gains, estimator_gains)
        self.imu_gravity = ImuGravity(TiltEstimator(wheel_radius_m=wheel_radius_m),
                                      GRAVITY_UPDATE_RAD)
        self.gravity_from_tilt = gravity_from_tilt
        self.odometry = WheelOdometry(wheel_radius_m, wheel_separation_m)
        self.reach_limit = False
        self.reach_clamps = 0  # targets pulled inside the reach
        self._level_targets = {}

    def sense_tilt(self, t_s: float, imu, wheel_rates) -> None:
        update = self.imu_gravity.update(t_s, imu.angular_velocity_rad_s,
                                         imu.linear_acceleration_m_s2,
                                         mean_wheel_rate_rad_s=float(np.mean(wheel_rates)))
        if self.gravity_from_tilt and update is not None and update.gravity_base_m_s2 is not None:
            self.estimator.set_gravity_base(update.gravity_base_m_s2)
            for ctl in self.controllers.values():
                ctl.set_gravity_base(update.gravity_base_m_s2)

    def level_frame(self, on: bool) -> None:
        """On: from now on the grasp machine's points and vectors are in the base frame as it
        is tilted now (the base frame at this tilt, kept level as the base pitches), and the
        last equilibrium target is re-sent every step, rotated with the tilt; off: the
        (tilting) base frame again."""
        self._frame0 = self.rotation_stabilized() if on else None
        self._frame_mode = "level" if on else None
        self._level_targets = {}

    def world_frame(self, mode: str) -> None:
        """The grasp machine in a level frame fixed to the floor by the wheel odometry:
        "follow" (its origin and heading: base_link's where `mark_odometry` was called; the
        machine's targets stay put while the base rolls, pitches or turns), "freeze" (from
        now on the frame moves with the base again, level, with the offset it has now: what
        the machine holds goes with the robot)."""
        if mode == "follow":
            self._frame_mode = "follow"
            self._frozen = None
            if not hasattr(self, "_level_targets"):
                self._level_targets = {}
        elif mode == "freeze":
            x, y, yaw = self.odometry.pose()
            self._frozen = (yaw, np.array([x, y, 0.0]))
            self._frame_mode = "freeze"
        else:
            raise ValueError(f"world frame mode must be follow or freeze, got {mode!r}")

    def hold_world_targets(self, targets_world: dict) -> str | None:
        """Each arm's equilibrium target at a floor-fixed point (odometry's level frame)
        [m], put into the base frame as it is now: the hands stay put while the base rolls
        under them. An error message, or None."""
        for arm, point in targets_world.items():
            error = self._set_equilibrium(arm, self.base_from_world(point))
            if error is not None:
                return error
        return None

    def mark_odometry(self) -> None:
        self.odometry.mark()

    def sense_odometry(self, wheel_angles_rad) -> None:
        self.odometry.update(wheel_angles_rad, self.imu_gravity.estimator.estimate.pitch_rad)

    @property
    def level_active(self) -> bool:
        return getattr(self, "_frame_mode", None) == "level"

    def _base_to_machine(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(R, t): machine point = R base point + t (vectors: R); None: the base frame."""
        mode = getattr(self, "_frame_mode", None)
        if mode is None:
            return None
        if mode == "level":
            return self._frame0.T @ self.rotation_stabilized(), np.zeros(3)
        if mode == "follow":
            x, y, yaw = self.odometry.pose()
            t = np.array([x, y, 0.0])
        else:
            yaw, t = self._frozen
        return _rotation_z(yaw) @ self.rotation_stabilized(), t

    def _world_pose(self) -> tuple[np.ndarray, np.ndarray]:
        x, y, yaw = self.odometry.pose()
        return _rotation_z(yaw), np.array([x, y, 0.0])

    def world_from_base(self, point_base_m) -> np.ndarray:
        """A base-frame point in the odometry's level frame fixed to the floor [m]."""
        rz, t = self._world_pose()
        return rz @ (self.rotation_stabilized() @ np.asarray(point_base_m, float)) + t

    def base_from_world(self, point_world_m) -> np.ndarray:
        rz, t = self._world_pose()
        return self.rotation_stabilized().T @ (rz.T @ (np.asarray(point_world_m, float) - t))

    def level_from_world(self, point_world_m) -> np.ndarray:
        """A floor-fixed point in the level frame at the axle now [m]."""
        rz, t = self._world_pose()
        return rz.T @ (np.asarray(point_world_m, float) - t)

    def sense(self) -> dict:
        sensed = super().sense()
        frame = self._base_to_machine()
        if frame is None:
            return sensed
        m, t = frame
        return {arm: dataclasses.replace(
            a, endpoint_m=m @ a.endpoint_m + t, equilibrium_m=m @ a.equilibrium_m + t,
            spring_force_n=m @ a.spring_force_n,
            force_n=None if a.force_n is None else m @ a.force_n) for arm, a in sensed.items()}

    def _reachable(self, arm: str, point_base_m: np.ndarray) -> np.ndarray:
        """With `reach_limit`: the point pulled inside the arm's reach (a shortened probe)."""
        if not getattr(self, "reach_limit", False):
            return point_base_m
        from ubot5_grasp.reach_limit import clamp_to_reach

        workspace = self.controllers[arm].workspace
        point, moved = clamp_to_reach(point_base_m, workspace.shoulder_m, workspace.max_reach_m,
                                      REACH_MARGIN_M)
        self.reach_clamps += int(moved)
        return point

    def _set_equilibrium(self, arm: str, point_base_m: np.ndarray) -> str | None:
        """The arm's equilibrium target straight to its controller (reach-limited); an error
        message, or None."""
        from ubot5_driver.arm_compliance import ComplianceError, EndpointTargetError

        try:
            self.controllers[arm].set_equilibrium_target(self._reachable(arm, point_base_m))
        except (ComplianceError, EndpointTargetError) as exc:
            return f"{arm} arm: {exc}"
        return None

    def carry_out(self, t_s: float, orders: dict) -> str | None:
        frame = self._base_to_machine()
        m, t = (np.eye(3), np.zeros(3)) if frame is None else frame
        rotated = {}
        for arm, order in orders.items():
            changes = {}
            if order.equilibrium_target_m is not None:
                self._level_targets[arm] = np.asarray(order.equilibrium_target_m, float).copy()
                changes["equilibrium_target_m"] = self._reachable(
                    arm, m.T @ (self._level_targets[arm] - t))
            if order.endpoint_target_m is not None:
                self._level_targets.pop(arm, None)
                changes["endpoint_target_m"] = self._reachable(
                    arm, m.T @ (np.asarray(order.endpoint_target_m, float) - t))
            if order.push is not None:
                changes["push"] = dataclasses.replace(order.push,
                                                      direction=m.T @ order.push.direction)
            rotated[arm] = dataclasses.replace(order, **changes)
        error = super().carry_out(t_s, rotated)
        if frame is None:  # the base frame: nothing to re-send
            self._level_targets = {}
            return error
        for arm, target in self._level_targets.items():
            order = rotated.get(arm)
            if order is not None and order.equilibrium_target_m is not None:
                continue
            if self.commands.get(arm) is None or self.commands[arm].mode != "compliant":
                continue
            resent = self._set_equilibrium(arm, m.T @ (target - t))
            if resent is not None:
                return resent
        return error

    def rotation_stabilized(self) -> np.ndarray:
        from ubot5_force.gravity_frame import rotation_stabilized_from_base

        e = self.imu_gravity.estimator.estimate
        return rotation_stabilized_from_base(e.roll_rad, e.pitch_rad)

    def load(self, source: str = "spring") -> tuple[float, float]:
        """(forward force [N], moment about the axle [N m]) of the sensed forces on the
        hands, gravity-aligned (see the module docstring for `source`)."""
        rotation = self.rotation_stabilized()
        force_total, moment = 0.0, 0.0
        for arm in ARMS:
            if arm not in self.commands:
                continue
            command = self.commands[arm]
            if source == "spring":
                force = -(np.asarray(command.spring_force_n, dtype=float)
                          + np.asarray(command.profile_force_n, dtype=float))
            else:
                force = self.force_n[arm]
            if force is None:
                continue
            f = rotation @ force
            p = rotation @ self.commands[arm].endpoint_position_m
            force_total += f[0]
            moment += p[2] * f[0] - p[0] * f[2]
        return force_total, moment

    def hand_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """(arms, 3) spring-sensed forces on the hands, gravity-aligned [N], and (arms, 3)
        the hands in the base frame [m]."""
        rotation = self.rotation_stabilized()
        forces, positions = [], []
        for arm in ARMS:
            command = self.commands.get(arm)
            if command is None:
                continue
            force = -(np.asarray(command.spring_force_n, dtype=float)
                      + np.asarray(command.profile_force_n, dtype=float))
            forces.append(rotation @ force)
            positions.append(np.asarray(command.endpoint_position_m, dtype=float))
        return np.array(forces).reshape(-1, 3), np.array(positions).reshape(-1, 3)


class _Frames:
    """Points between the grasp machine's frame (the floor-fixed level frame with
    `world_frame`, else the tilting base frame), that floor-fixed frame ("world") and the
    level frame at the axle now, for the self-placement."""

    def __init__(self, software: _TiltedSoftware, world_frame: bool):
        self._software = software
        self._world = world_frame

    def machine_to_world(self, point_m) -> np.ndarray:
        p = np.asarray(point_m, float)
        return p.copy() if self._world else self._software.world_from_base(p)

    def world_to_machine(self, point_m) -> np.ndarray:
        p = np.asarray(point_m, float)
        return p.copy() if self._world else self._software.base_from_world(p)

    def world_to_level(self, point_m) -> np.ndarray:
        return self._software.level_from_world(point_m)


def _pedestal_force_n(sim, name: str) -> float:
    """The robot's contact normal force on the bucket's pedestal (truth) [N]."""
    bodies = sim.world._objects[name]
    if len(bodies) < 2:
        return 0.0
    return float(sum(c[9] for c in sim.world._p.getContactPoints(bodyA=sim.world.robot_id,
                                                                   bodyB=bodies[1])))


def run_balancing_trial(seed: int, spec: BucketSpec, settings=None, compliance_config=None,
                        gains=None, estimator_gains=None, timeout_s: float = 150.0,
                        load_model: str = "payload", load_source: str = "spring",
                        gravity_from_tilt: bool = True,
                        position_hold: bool = True, level_frame: bool = True,
                        carry_tuning: bool = True, back_off: bool = True,
                        pedestal_clearance_m: float = PEDESTAL_CLEARANCE_M,
                        probe_feedforward: float = PROBE_FEEDFORWARD,
                        carry_position_tolerance_m: float | None = None,
                        placement="default", world_frame: bool = False,
                        reach_limit: bool = True, station_keeping: bool = False,
                        given_mass_kg: float | None = None,
                        null_space_hold_nm_per_rad: float = NULL_SPACE_HOLD_NM_PER_RAD,
                        lift_speed_tolerance_m_s: float | None = LIFT_SPEED_TOLERANCE_M_S,
                        hold_yaw_tolerance_rad: float | None = HOLD_YAW_TOLERANCE_RAD,
                        progress=None) -> BalanceTrialLog:
    """One grasp of one bucket by the balancing robot `seed`; the log keeps truth apart.
    `settings`: the grasp machine's (default `balance_settings()`); `pedestal_clearance_m`:
    the torso's front to the pedestal with the bucket where the goal says [m]; `placement`:
    ubot5_grasp `PlacementSettings` ("default": the defaults; None: off): probe once, drive
    to the object by odometry, then grasp (`grasp_placement.Placement`);
    `lift_speed_tolerance_m_s`: the LQR's speed tolerance in the lift and the hold
    (`lift_config`; None: the carry tuning there too); `hold_yaw_tolerance_rad`: the LQR's
    yaw tolerance while it holds its place (`hold_config`; None: the driving tuning's)."""
    from ubot5_driver.payload_estimator import PayloadEstimator
    from ubot5_grasp.grasp_machine import (
        PROBING_PHASES,
        REASON_LIMITS,
        GraspGoal,
        GraspMachine,
    )
    from ubot5_grasp.ready_posture import load_ready_posture
    from ubot5_sim.pybullet_world import STAND_CLEARANCE_M

    from ubot5_experiments.balance_harness import BalancingRobot
    from ubot5_experiments.grasp_placement import Placement

    if load_model not in LOAD_MODELS:
        raise ValueError(f"load_model must be one of {LOAD_MODELS}, got {load_model!r}")
    if load_model == "observed" and given_mass_kg is not None and not (
            np.isfinite(given_mass_kg) and given_mass_kg > 0.0):
        raise ValueError(f"the observed load's cap must be > 0 kg, got {given_mass_kg!r}")
    if load_model == "given" and not (given_mass_kg is not None and np.isfinite(given_mass_kg)
                                      and given_mass_kg > 0.0):
        raise ValueError(f'load_model "given" needs the object\'s mass > 0 kg, got '
                         f"{given_mass_kg!r}")
    if not (np.isfinite(null_space_hold_nm_per_rad) and null_space_hold_nm_per_rad >= 0.0):
        raise ValueError(f"null-space hold stiffness must be >= 0 N m/rad, got "
                         f"{null_space_hold_nm_per_rad!r}")
    from ubot5_driver.balance_controller import BalanceConfig

    position_hold_config = hold_config(hold_yaw_tolerance_rad
                                       or BalanceConfig().yaw_tolerance_rad)
    lift_tuning = (None if lift_speed_tolerance_m_s is None or not carry_tuning
                   else lift_config(carry_position_tolerance_m, lift_speed_tolerance_m_s))
    settings = settings or balance_settings()
    wall0 = time.monotonic()
    ready = load_ready_posture()
    robot = BalancingRobot(seed, config=position_hold_config if position_hold else None,
                           initial_positions_rad=ready)
    sim = robot.sim
    log = BalanceTrialLog(spec=spec, records=[], outcome=None)
    try:
        robot.command_arms(ready)
        if not robot.run(SETTLE_S):
            log.fell, log.fall_time_s = True, sim.time_s
            return log
        origin = robot.base_position_m().copy()  # the axle, world
        to_world = _rotation_z(robot.base_yaw_rad())
        nominal = goal_center_xy_m(spec, pedestal_clearance_m)
        true_xy = nominal + np.asarray(spec.offset_xy_m, dtype=float)
        pedestal_top = PEDESTAL_TOP_M - STAND_CLEARANCE_M  # the same height above the axle
        bucket_world = origin + to_world @ np.array([true_xy[0], true_xy[1], 0.0])
        name = sim.spawn_bucket(spec.diameter_m, BUCKET_HEIGHT_M, spec.mass_kg, spec.friction,
                                (bucket_world[0], bucket_world[1], pedestal_top))
        truth = _Truth(sim, name)
        params = robot.model.parameters()
        software = _TiltedSoftware(sim, compliance_config, gains, estimator_gains,
                                   params.wheel_radius_m, gravity_from_tilt,
                                   params.wheel_separation_m)
        software.reach_limit = reach_limit
        wheels = robot._wheel_idx

        back_off_until = [None]
        if placement == "default":
            from ubot5_grasp.self_placement import PlacementSettings

            placement = PlacementSettings()
        place = (None if placement is None else
                 Placement(placement, software.odometry, _Frames(software, world_frame),
                           settings.approach_half_width_m))

        station = [None]  # the odometry x the axle is kept at from the lift on [m]
        held_world = {}  # waiting to squeeze: each hand's equilibrium, floor-fixed [m]
        return_drive = [None]  # waiting to squeeze: (until [s], twist [m/s]) back to the start
        moment_reference = 0.0  # the load observer's moment when the squeeze began [N m]

        def period() -> bool:
            if station[0] is not None:
                error = station[0] - software.odometry.pose()[0]
                robot.controller.command_twist(float(np.clip(
                    STATION_GAIN_1_S * error, -STATION_SPEED_M_S, STATION_SPEED_M_S)), 0.0)
            elif back_off_until[0] is not None and sim.time_s < back_off_until[0]:
                robot.controller.command_twist(-BACK_OFF_SPEED_M_S, 0.0)
            elif return_drive[0] is not None:
                until, speed = return_drive[0]
                robot.controller.command_twist(speed if sim.time_s < until else 0.0, 0.0)
            if place is not None and place.drive is not None:
                robot.controller.command_twist(place.drive_speed(sim.time_s), 0.0)
            out = robot.period()
            q, qd = sim.joint_state()
            software.sense_tilt(sim.time_s, robot.last_imu, qd[wheels])
            software.sense_odometry(q[wheels])
            software.control_cycle(sim.time_s)
            return not (out.fallen or robot.truly_fallen())

        for _ in range(100):  # 0.2 s: the arms' controllers take over the ready posture
            if not period():
                log.fell, log.fall_time_s = True, sim.time_s
                return log
        machine = GraspMachine(settings)
        # The operator gives the bucket level (gravity-aligned); the software puts it in the
        # tilting base frame with its own tilt estimate.
        axle_height = robot.model.parameters().wheel_radius_m
        center_level = np.array([nominal[0], nominal[1],
                                 pedestal_top + BUCKET_HEIGHT_M / 2 - axle_height])
        software.mark_odometry()  # the odometry's floor-fixed level frame: here
        if world_frame:  # the machine's frame: that one
            software.world_frame("follow")
            center_base = center_level
        else:
            center_base = software.rotation_stabilized().T @ center_level
        machine.start(GraspGoal(object_center_m=center_base,
                                object_height_m=BUCKET_HEIGHT_M), sim.time_s)
        plane_above_center_m = settings.grasp_height_fraction * BUCKET_HEIGHT_M
        keys = ("t", "phase", "bucket", "left_true", "right_true", "left_eq", "right_eq",
                "left_x", "right_x", "left_force", "right_force", "left_current",
                "right_current", "left_limit", "right_limit", "bucket_force")
        log.samples = {k: [] for k in keys}
        log.base = {k: [] for k in ("drift", "pitch", "equilibrium", "lean_ff", "payload_kg",
                                    "currents", "saturated", "pedestal_force", "stage_drift",
                                    "load_moment", "load_force", "position_error")}
        stage_origin = origin.copy()  # the axle where the present probing stage began
        payload = PayloadEstimator(PAYLOAD_TIME_CONSTANT_S)
        controller = robot.controller
        phase = machine.phase
        world_rel = to_world.T  # world offsets -> the start's heading (x forward)
        cycle = 0
        load_reference = None
        load_filtered = np.zeros(2)
        probe_load = np.zeros(2)
        t_end = sim.time_s + timeout_s
        outcome = None
        out = None
        while sim.time_s < t_end and outcome is None:
            if not period():
                log.fell, log.fall_time_s = True, sim.time_s
                break
            cycle += 1
            if cycle % MACHINE_EVERY == 0:
                software.estimate_forces(sim.time_s)
                if load_model in ("payload", "given", "observed"):
                    if machine.phase in LOAD_PHASES:
                        if not payload.active:
                            payload.start()
                            load_since = sim.time_s
                        estimate = payload.update(MACHINE_EVERY / 500.0,
                                                  *software.hand_forces())
                        mass = estimate.mass_kg
                        if load_model == "given":
                            mass = given_mass_kg * min(1.0, (sim.time_s - load_since)
                                                       / GIVEN_MASS_RAMP_S)
                        elif load_model == "observed":
                            mass = _observed_mass_kg(
                                robot.last.load_moment_nm - moment_reference,
                                software.rotation_stabilized() @ estimate.position_base_m,
                                given_mass_kg or OBSERVED_MAX_MASS_KG)
                        controller.set_payload(mass, estimate.position_base_m)
                    elif payload.active:
                        payload.stop()
                        controller.set_payload(0.0)
                elif load_model == "feedforward" and machine.phase in LOAD_PHASES:
                    load = np.array(software.load(load_source))
                    if load_reference is None:
                        load_reference, load_filtered = load, np.zeros(2)
                    alpha = MACHINE_EVERY / (500.0 * LOAD_TIME_CONSTANT_S)
                    load_filtered += alpha * (load - load_reference - load_filtered)
                    robot.controller.set_load_feedforward(*load_filtered)
                elif load_reference is not None:
                    robot.controller.set_load_feedforward(0.0, 0.0)
                    load_reference = None
                if probe_feedforward > 0.0:
                    if machine.phase in PROBING_PHASES:
                        alpha = MACHINE_EVERY / (500.0 * PROBE_LOAD_TIME_CONSTANT_S)
                        probe_load += alpha * (probe_feedforward
                                               * np.array(software.load("spring"))
                                               - probe_load)
                        controller.set_load_feedforward(*probe_load)
                    elif np.any(probe_load != 0.0):
                        probe_load[:] = 0.0
                        controller.set_load_feedforward(0.0, 0.0)
                plane_z = center_level[2] + plane_above_center_m  # world
                if place is not None and place.stage in ("open", "drive"):
                    orders, placed = place.step(sim.time_s, software.sense(), plane_z)
                    if orders is not None:
                        error = software.carry_out(sim.time_s, orders)
                        if error is not None:
                            log.events.append((sim.time_s, f"placement: {error}"))
                    if placed:  # the grasp proper, from where the robot stands now
                        machine = GraspMachine(settings)
                        goal_center = place.frames.world_to_machine(
                            np.array([*place.center_xy_m, center_level[2]]))
                        machine.start(GraspGoal(object_center_m=goal_center,
                                                object_height_m=BUCKET_HEIGHT_M), sim.time_s)
                        stage_origin = robot.base_position_m().copy()
                        log.events.append((sim.time_s, "placed"))
                out = (None if place is not None and place.stage in ("open", "drive")
                       else machine.step(sim.time_s, software.sense()))
                if out is not None and place is not None and place.stage in ("probe",
                                                                              "release"):
                    out = place.watch(sim.time_s, out, machine, plane_z)
                    if place.stage == "release" and machine.phase in ("squeeze", "retract"):
                        phase = machine.phase  # cancelled: no squeeze or retract tuning
            if out is not None and cycle % MACHINE_EVERY == 0:
                # While the machine waits to squeeze (`squeeze_delay_s`) the robot keeps its
                # probing configuration and drives back to where the grasp began.
                current = SQUEEZE_WAIT if machine.waiting_to_squeeze else machine.phase
                if current != phase:
                    phase = current
                    if phase == "squeeze":
                        moment_reference = robot.last.load_moment_nm
                    if phase == SQUEEZE_WAIT:  # back to where the grasp began, by odometry
                        behind = -software.odometry.pose()[0]
                        return_drive[0] = (sim.time_s + abs(behind) / RETURN_SPEED_M_S,
                                           float(np.copysign(RETURN_SPEED_M_S, behind)))
                        held_world.update({arm: software.world_from_base(
                            software.commands[arm].equilibrium_m) for arm in ARMS})
                    elif phase == "squeeze" and held_world:
                        return_drive[0] = None
                        controller.command_twist(0.0, 0.0)
                        held_world.clear()
                    if phase == "lift" and station_keeping:
                        station[0] = software.odometry.pose()[0] - BACK_OFF_M
                    elif phase == "lift" and back_off:
                        back_off_until[0] = sim.time_s + BACK_OFF_M / BACK_OFF_SPEED_M_S
                    if phase in ("release", "done"):
                        station[0] = None
                    controller.freeze_integral(phase in TETHERED_PHASES)
                    if null_space_hold_nm_per_rad > 0.0:
                        for arm_controller in software.controllers.values():
                            arm_controller.hold_null_posture(
                                null_space_hold_nm_per_rad if phase in CARRY_PHASES
                                else None)
                    if lift_tuning is not None and phase in LIFT_TUNED_PHASES:
                        controller.retune(lift_tuning)
                    elif carry_tuning and phase in CARRY_PHASES:
                        controller.retune(carry_config(carry_position_tolerance_m))
                    elif position_hold and phase not in CARRY_PHASES:
                        controller.retune(position_hold_config)
                    if world_frame:
                        if phase in LEVEL_PHASES and phase == "squeeze":
                            software.world_frame("freeze")
                    elif level_frame and (phase in LEVEL_PHASES) != software.level_active:
                        software.level_frame(phase in LEVEL_PHASES)
                error = software.carry_out(sim.time_s, out.orders)
                if error is None and held_world and phase == SQUEEZE_WAIT:
                    error = software.hold_world_targets(held_world)
                if error is not None:
                    machine.cancel(REASON_LIMITS, error)
                if out.phase_changed:
                    log.events.append((sim.time_s, machine.phase))
                if out.record is not None:
                    log.records.append(out.record)
                    position, orientation = sim.world.base_pose()
                    rotation = np.array(sim.world._p.getMatrixFromQuaternion(
                        orientation)).reshape(3, 3)
                    log.truth_at_record.append(rotation.T @ (truth.bucket_position_m()
                                                             - position))
                if out.outcome is not None:
                    outcome = out.outcome
            if cycle % LOG_EVERY == 0:
                s = log.samples
                s["t"].append(sim.time_s)
                s["phase"].append(machine.phase if place is None
                                  else place.label(machine.phase))
                s["bucket"].append(world_rel @ (truth.bucket_position_m() - origin))
                force, links = truth.robot_force_on_bucket_n()
                s["bucket_force"].append(world_rel @ force)
                log.touching.update(links)
                for arm in ARMS:
                    s[f"{arm}_true"].append(world_rel @ (truth.end_effector_m(arm) - origin))
                    c = software.commands[arm]
                    s[f"{arm}_eq"].append(c.equilibrium_m.copy())
                    s[f"{arm}_x"].append(c.endpoint_position_m.copy())
                    s[f"{arm}_force"].append(truth.contact_force_n(arm))
                    current = c.currents_a if c.currents_a is not None else np.full(4, np.nan)
                    s[f"{arm}_current"].append(np.asarray(current, float).copy())
                    s[f"{arm}_limit"].append(np.asarray(c.current_limit_a, float).copy())
                log.base["drift"].append(world_rel @ (robot.base_position_m() - origin))
                log.base["stage_drift"].append(world_rel @ (robot.base_position_m()
                                                            - stage_origin))
                log.base["pitch"].append(robot.true_pitch_rad())
                log.base["lean_ff"].append(controller.load_feedforward(
                    controller.gains.params)[1])
                log.base["equilibrium"].append(controller.gains.params.equilibrium_pitch_rad)
                log.base["payload_kg"].append(0.0 if controller.payload is None
                                              else controller.payload.mass_kg)
                last = robot.last
                log.base["currents"].append(np.asarray(last.currents_a, float).copy())
                log.base["saturated"].append(bool(last.saturated))
                log.base["pedestal_force"].append(_pedestal_force_n(sim, name))
                log.base["load_moment"].append(last.load_moment_nm)
                log.base["load_force"].append(last.load_force_n)
                log.base["position_error"].append(last.position_error_m)
            if progress is not None and cycle % 2500 == 0:
                progress(sim.time_s, machine.phase, len(log.records))
        log.outcome = outcome
        if place is not None:
            log.placement = place.summary()
        log.placement["reach_clamps"] = software.reach_clamps
        log.wall_s = time.monotonic() - wall0
        log.samples = {k: (v if k == "phase" else np.asarray(v)) for k, v in log.samples.items()}
        log.base = {k: np.asarray(v) for k, v in log.base.items()}
        return log
    finally:
        sim.close()
