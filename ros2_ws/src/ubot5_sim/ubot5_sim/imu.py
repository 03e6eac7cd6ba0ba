"""The simulated inertial measurement unit on the chassis: a 3-axis accelerometer and gyroscope.

Readings are in the IMU frame (`imu_link`, axes of base_link):
  accelerometer: the specific force R^T (a - g) [m/s^2] of the IMU point (at rest, level:
                 +9.81 on z), a averaged over the last simulator step() call (what a sensor's
                 anti-aliasing filter at that sample rate reports), plus a constant bias and
                 white noise per reading;
  gyroscope:     the body's angular velocity [rad/s] plus a constant bias and white noise.
Biases and noise levels are drawn per robot from the seed, within the ranges of the `imu`
section of config/hardware_truth.yaml (private truth: the robot's software must estimate them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRAVITY_WORLD_M_S2 = np.array([0.0, 0.0, -9.81])


class ImuConfigError(ValueError):
    """The imu section of the hardware truth is missing a value or holds an invalid one."""


@dataclass(frozen=True)
class ImuTruth:
    """One robot's IMU errors."""

    gyro_bias_rad_s: np.ndarray  # (3,)
    gyro_noise_std_rad_s: float
    accel_bias_m_s2: np.ndarray  # (3,)
    accel_noise_std_m_s2: float


@dataclass(frozen=True)
class ImuReading:
    """One IMU sample, IMU frame."""

    linear_acceleration_m_s2: np.ndarray  # specific force (3,)
    angular_velocity_rad_s: np.ndarray  # (3,)


def _range(section: dict, key: str) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in section[key])
    except (KeyError, TypeError, ValueError) as exc:
        raise ImuConfigError(f"hardware truth imu.{key}: expected [low, high] ({exc})") from exc
    if not (np.isfinite(low) and np.isfinite(high) and low <= high):
        raise ImuConfigError(f"hardware truth imu.{key}: need finite low <= high")
    return low, high


def draw_imu_truth(config: dict, rng: np.random.Generator) -> ImuTruth:
    """The IMU errors of one robot from the `imu` section of the hardware truth config."""
    section = config.get("imu")
    if not isinstance(section, dict):
        raise ImuConfigError("hardware truth: no imu section")
    gyro_bias = _range(section, "gyro_bias_rad_s")
    gyro_noise = _range(section, "gyro_noise_std_rad_s")
    accel_bias = _range(section, "accel_bias_m_s2")
    accel_noise = _range(section, "accel_noise_std_m_s2")
    if min(gyro_noise[0], accel_noise[0]) < 0:
        raise ImuConfigError("hardware truth imu: noise levels must be >= 0")
    return ImuTruth(gyro_bias_rad_s=rng.uniform(*gyro_bias, 3),
                    gyro_noise_std_rad_s=float(rng.uniform(*gyro_noise)),
                    accel_bias_m_s2=rng.uniform(*accel_bias, 3),
                    accel_noise_std_m_s2=float(rng.uniform(*accel_noise)))


class SimulatedImu:
    """Turns the base's true motion into IMU readings with this robot's errors."""

    def __init__(self, truth: ImuTruth, position_in_base_m: np.ndarray,
                 rng: np.random.Generator):
        self.truth = truth
        self.position_in_base_m = np.asarray(position_in_base_m, dtype=float)
        self._rng = rng
        self._velocity_world_m_s: np.ndarray | None = None
        self._acceleration_world_m_s2 = np.zeros(3)
        self._rotation_world_from_base = np.eye(3)
        self._angular_velocity_world_rad_s = np.zeros(3)

    def reset(self) -> None:
        self._velocity_world_m_s = None
        self._acceleration_world_m_s2 = np.zeros(3)

    def update(self, rotation_world_from_base: np.ndarray, base_velocity_world_m_s: np.ndarray,
               angular_velocity_world_rad_s: np.ndarray, elapsed_s: float) -> None:
        """The base's state after `elapsed_s` [s] of simulation (once per step() call)."""
        arm = rotation_world_from_base @ self.position_in_base_m
        w = angular_velocity_world_rad_s
        velocity = base_velocity_world_m_s + np.array(
            [w[1] * arm[2] - w[2] * arm[1], w[2] * arm[0] - w[0] * arm[2],
             w[0] * arm[1] - w[1] * arm[0]])
        if self._velocity_world_m_s is not None and elapsed_s > 0:
            self._acceleration_world_m_s2 = (velocity - self._velocity_world_m_s) / elapsed_s
        self._velocity_world_m_s = velocity
        self._rotation_world_from_base = rotation_world_from_base
        self._angular_velocity_world_rad_s = angular_velocity_world_rad_s

    def true_reading(self) -> ImuReading:
        """The error-free reading (truth, for scoring)."""
        base_from_world = self._rotation_world_from_base.T
        return ImuReading(
            linear_acceleration_m_s2=base_from_world @ (self._acceleration_world_m_s2
                                                        - GRAVITY_WORLD_M_S2),
            angular_velocity_rad_s=base_from_world @ self._angular_velocity_world_rad_s)

    def read(self) -> ImuReading:
        """A reading as the sensor reports it: true value + bias + white noise."""
        true = self.true_reading()
        t = self.truth
        return ImuReading(
            linear_acceleration_m_s2=(true.linear_acceleration_m_s2 + t.accel_bias_m_s2
                                      + self._rng.normal(0.0, t.accel_noise_std_m_s2, 3)),
            angular_velocity_rad_s=(true.angular_velocity_rad_s + t.gyro_bias_rad_s
                                    + self._rng.normal(0.0, t.gyro_noise_std_rad_s, 3)))
