"""The ROS side of `ImuGravity` for nodes that follow the base's tilt: its parameters, the
sensor_msgs/Imu conversion, and the wheels' mean rate from the latest joint_states.

Used by the force estimator and the compliance controller, so both declare the same
parameters (each in its own YAML) and read the IMU the same way.
"""

from __future__ import annotations

import math

from sensor_msgs.msg import Imu, JointState
from ubot5_node_support.parameters import ParameterRangeError

from ubot5_force.imu_gravity import ImuGravity, ImuGravityUpdate
from ubot5_force.tilt_estimator import TiltEstimator


def declare_imu_gravity_parameters(declare) -> dict:
    """Declare the tilt-filter parameters with `declare(name, default, description[, lo, hi])`
    (e.g. functools.partial(declare_described, node)); their values by name. Raises
    ParameterRangeError for a wheel list that is neither two names nor empty."""
    params = {
        "gravity_from_tilt": declare(
            "gravity_from_tilt", True,
            "the model's gravity follows the IMU tilt (false: always -z of base_link)"),
        "gravity_update_rad": declare(
            "gravity_update_rad", 0.002,
            "re-evaluate the model's gravity when the tilt moved by more than this [rad]",
            0.0, 0.5),
        "tilt_correction_gain_1_s": declare(
            "tilt_correction_gain_1_s", 2.0,
            "tilt filter: accelerometer correction gain [1/s]", 0.01, 100.0),
        "tilt_bias_gain_1_s2": declare(
            "tilt_bias_gain_1_s2", 0.5, "tilt filter: gyro-bias learning gain [1/s^2]",
            0.0, 100.0),
        "wheel_radius_m": declare(
            "wheel_radius_m", 0.10, "wheel radius for the axle's acceleration [m]", 0.01, 1.0),
        "wheel_joints": list(declare(
            "wheel_joints", ["left_wheel_joint", "right_wheel_joint"],
            "wheel joints in joint_states (their mean rate gives the axle's acceleration, "
            "removed from the accelerometer; empty: assume none)")),
    }
    if len(params["wheel_joints"]) not in (0, 2):
        raise ParameterRangeError("wheel_joints: two names (left, right) or none")
    return params


class ImuGravityInput:
    """An `ImuGravity` configured from the parameters of `declare_imu_gravity_parameters`."""

    def __init__(self, params: dict):
        self.gravity_from_tilt = bool(params["gravity_from_tilt"])
        self.wheel_joints = tuple(params["wheel_joints"])
        self.tracker = ImuGravity(
            TiltEstimator(params["tilt_correction_gain_1_s"], params["tilt_bias_gain_1_s2"],
                          wheel_radius_m=params["wheel_radius_m"]),
            params["gravity_update_rad"])

    def update(self, msg: Imu, joint_state: JointState | None) -> ImuGravityUpdate | None:
        """One IMU sample (with the newest joint_states for the wheel rate, or None). Raises
        `TiltEstimatorError` on a bad sample; None for a repeated stamp."""
        stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        w, a = msg.angular_velocity, msg.linear_acceleration
        return self.tracker.update(stamp_s, (w.x, w.y, w.z), (a.x, a.y, a.z),
                                   mean_wheel_rate_rad_s=self.mean_wheel_rate_rad_s(joint_state))

    def mean_wheel_rate_rad_s(self, joint_state: JointState | None) -> float | None:
        """The wheels' mean rate [rad/s] in `joint_state`; None if unknown or not finite."""
        if not self.wheel_joints or joint_state is None:
            return None
        try:
            rates = [joint_state.velocity[joint_state.name.index(n)] for n in self.wheel_joints]
        except (ValueError, IndexError):
            return None
        mean = sum(rates) / len(rates)
        return mean if math.isfinite(mean) else None
