# Default gains of the on-board (FPGA) motor servo, per joint kind (the kind is the token of
# the joint name: left_arm_tilt_joint is a "tilt"). The servo outputs a motor current [A].
# Units: position_kp [A/rad], position_kd [A s/rad], velocity_kp [A s/rad],
# velocity_ki [A/rad] (current per radian of integrated velocity error), current_limit [A].
#
# Position mode is a PD without integral term: the motor torque is proportional to the
# position error, which the thesis's stiction routine relies on (3.2). Joint stiffness
# kp * torque_per_amp * 0.70: tilt 120 * 3.34 * 0.7 = 281 N m/rad, pan 236, twist 95, elbow
# 189, so the stiction torques (tilt ~1 N m) correspond to position errors of 3-5 mrad (the
# thesis moves a joint by 0.003 rad in its stiction routine).
#
# Damping is limited by the servo rate, not by the joints' typical inertia: the URDF models no
# rotor inertia, and with the arm folded or aligned with a joint axis the effective inertia of
# tilt and twist falls to 0.3 and 0.2 g m^2 (1 / max (M^-1)_ii over random postures). The
# gains keep the 2 kHz closed loop (semi-implicit Euler, back-driven gain torque_per_amp / eta
# with the lowest true eta) stable over random postures of the URDF with a gain margin of 1.5
# (test_servo.py checks it). Tilt and twist are therefore lightly damped by the servo and rely
# on joint friction; adding the motors' reflected rotor inertia to the model would allow larger
# kd.
#
# Wheels: the velocity PI is tuned for the robot on its wheels (drive mode), where each wheel
# carries about half the robot's mass, m r^2 / 2 = 0.09 kg m^2 at the wheel: kp gives a
# ~80 ms time constant and ki a nearly critically damped loop; the free wheels of the stand
# (0.004 kg m^2) are overdamped with these gains.
#
# Current limits: the H-bridge's 3 A continuous (hbridge_continuous_current_a, also applied
# on top of these) for the wheels and tilt (tilt motor rated 5 A); 2.8 A, twice the 1.4 A
# continuous rating, for the trunk, pan, twist and elbow motors, as a short-term peak. Thermal
# protection of the motors (thesis 2.5.3) is the robot software's job, not the servo's.
servo_rate_hz: 2000.0
kinds:
  wheel:
    position_kp_a_per_rad: 10.0
    position_kd_a_s_per_rad: 0.3
    velocity_kp_a_s_per_rad: 3.0
    velocity_ki_a_per_rad: 10.0
    current_limit_a: 3.0
  trunk:
    position_kp_a_per_rad: 100.0
    position_kd_a_s_per_rad: 4.0
    velocity_kp_a_s_per_rad: 4.0
    velocity_ki_a_per_rad: 100.0
    current_limit_a: 2.8
  tilt:
    position_kp_a_per_rad: 120.0
    position_kd_a_s_per_rad: 0.08
    velocity_kp_a_s_per_rad: 0.08
    velocity_ki_a_per_rad: 120.0
    current_limit_a: 3.0
  pan:
    position_kp_a_per_rad: 150.0
    position_kd_a_s_per_rad: 2.5
    velocity_kp_a_s_per_rad: 2.5
    velocity_ki_a_per_rad: 150.0
    current_limit_a: 2.8
  twist:
    position_kp_a_per_rad: 80.0
    position_kd_a_s_per_rad: 0.03
    velocity_kp_a_s_per_rad: 0.03
    velocity_ki_a_per_rad: 80.0
    current_limit_a: 2.8
  elbow:
    position_kp_a_per_rad: 120.0
    position_kd_a_s_per_rad: 0.4
    velocity_kp_a_s_per_rad: 0.4
    velocity_ki_a_per_rad: 120.0
    current_limit_a: 2.8
