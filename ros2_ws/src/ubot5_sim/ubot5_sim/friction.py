"""Joint transmission losses and friction, in the form the PyBullet joints apply them.

Per joint and step the world applies `tau_applied` as a joint torque and a velocity motor
with target velocity 0 and maximum force `friction_limit`. The velocity motor holds the joint
exactly while the rest of the joint torque stays within +-friction_limit, and opposes motion
with friction_limit once the joint slides.

With a gearhead of efficiency eta and motor torque tau_m (as joint torque, Kt I Rg Rp), a joint
at rest holds any load torque L against the motor in the band

    eta tau_m - F  <=  L  <=  tau_m / eta + F        (tau_m > 0; mirrored for tau_m < 0)

where F is the static friction: the motor lifts the load only with eta tau_m (eq. 2.1) and the
load back-drives the motor only beyond tau_m / eta (eq. 2.2). The band's centre is applied as
the torque and its half-width as the velocity motor's limit, so sliding forward gives
eta tau_m - F and sliding backward tau_m / eta + F, the power flowing in the right direction.
"""

from __future__ import annotations

import numpy as np


def transmission_torques(tau_motor_nm, joint_velocity_rad_s, efficiency, stiction_nm,
                         coulomb_nm, viscous_nm_s_per_rad, stick_velocity_rad_s=1e-3):
    """Joint torque and friction limit for the motor torques (arrays over joints, or scalars).

    tau_motor_nm: motor torque reflected to the joint, torque_per_amp_nm * I [N m].
    joint_velocity_rad_s: joint velocity [rad/s].
    efficiency: true gearhead + transmission efficiency eta, in (0, 1] [-].
    stiction_nm, coulomb_nm: static and kinetic friction torque [N m] (Karnopp: the static
    level applies while |v| < stick_velocity_rad_s [rad/s], the kinetic level when sliding).
    viscous_nm_s_per_rad: viscous friction coefficient b [N m s/rad], folded into
    tau_applied as -b v.

    Returns (tau_applied_nm, friction_limit_nm), both [N m]: the band centre
    tau_m (eta + 1/eta) / 2 - b v, and the half-width |tau_m| (1/eta - eta) / 2 + F.
    """
    centre_gain = 0.5 * (efficiency + 1.0 / efficiency)
    half_width_gain = centre_gain - efficiency  # (1/eta - eta) / 2
    tau_applied_nm = tau_motor_nm * centre_gain
    tau_applied_nm -= viscous_nm_s_per_rad * joint_velocity_rad_s
    friction_limit_nm = np.abs(tau_motor_nm) * half_width_gain
    sticking = np.abs(joint_velocity_rad_s) < stick_velocity_rad_s
    friction_limit_nm += np.where(sticking, stiction_nm, coulomb_nm)
    return tau_applied_nm, friction_limit_nm
