# PRIVATE hardware truth of the simulated uBot-5: how this robot's hardware deviates from the
# nominal actuator table (urdf/ubot5_actuators.yaml). Only the simulator reads this; the
# estimator, controllers and grasp server must never see it (hardware model page).
#
# Every [lo, hi] pair is a uniform range; one value is drawn per joint (per current-sense
# channel) from the robot's seed, so a seed is a repeatable robot and another seed another robot.
# Units: currents [A], torques [N m], viscous coefficients [N m s/rad], times [s], fractions [-].

current_sense:
  # The per-channel gain error at 25 C is not set here: it is drawn uniformly within
  # +-(current_sense_tolerance_25c * (1 + sense_resistor_tolerance)) of the actuator table,
  # i.e. +-13.8 % x 1.01 = +-13.94 % (thesis 2.4.1).
  # Zero offset of the H-bridge sense output and ADC front end (a few mA, about 2 LSB).
  offset_a: [-0.004, 0.004]
  # Gaussian noise of a reading, RMS. Project choice (the thesis gives none): 3-5 mA,
  # i.e. about 2-3 LSB of the 1.6 mA ADC, typical of a PWM-switched H-bridge sense output.
  noise_std_a: [0.003, 0.005]
  # Thermal drift (thesis 2.4.1): after a step to about 1.5 A the reading rises by a couple of
  # hundred mA over a few seconds, settling in about 30 s. Modelled as a first-order heating
  # state per channel driven by I^2 that raises the channel gain; `rise_at_reference_a` is the
  # settled extra reading at `reference_current_a`. With time constants of 4-6 s the rise is
  # >= 80 % complete after 10 s and within about 1 LSB of its final value after 30 s.
  # The gain including drift is capped at 1 + current_sense_tolerance_full_range (+20.5 %),
  # so channels whose 25 C gain is already high drift less.
  thermal_drift:
    reference_current_a: 1.5
    rise_at_reference_a: [0.19, 0.23]
    time_constant_s: [4.0, 6.0]

# True gearhead + transmission efficiency per transmission kind, below the nominal 0.70 the
# software assumes (thesis 2.4.1, Figure 2.1: computed torque below applied torque). Cable
# joints (tilt, elbow) a few % lossier than the datasheet; belt joints (pan, twist, trunk) at
# least 10 points (>= 14 %) less efficient than any cable joint; wheel gearheads in between.
efficiency:
  cable: [0.64, 0.68]
  belt: [0.50, 0.54]
  gear: [0.60, 0.66]

# Joint friction per joint kind (the kind is the token of the joint name: left_arm_tilt_joint
# is a "tilt"). Stiction is chosen so that about 3 N at the end-effector is needed to move an
# arm (thesis 3.2): tilt 1 N m over the 0.40 m arm, pan likewise with a shorter lever on
# average, twist and elbow the 3 N over their 0.1-0.2 m levers. Kinetic (Coulomb) friction is
# a fraction of stiction; viscous friction is small next to it at the joints' speeds.
friction:
  coulomb_fraction_of_stiction: [0.6, 0.8]
  kinds:
    wheel: {stiction_nm: [0.04, 0.08], viscous_nm_s_per_rad: [0.002, 0.005]}
    trunk: {stiction_nm: [1.0, 1.5], viscous_nm_s_per_rad: [0.05, 0.10]}
    tilt: {stiction_nm: [0.8, 1.1], viscous_nm_s_per_rad: [0.03, 0.06]}
    pan: {stiction_nm: [0.6, 0.9], viscous_nm_s_per_rad: [0.02, 0.05]}
    twist: {stiction_nm: [0.30, 0.45], viscous_nm_s_per_rad: [0.01, 0.02]}
    elbow: {stiction_nm: [0.40, 0.60], viscous_nm_s_per_rad: [0.01, 0.03]}

# The chassis IMU (a MEMS accelerometer + gyroscope, read at 500 Hz). Project choice (the
# thesis gives none), typical of an MPU-6000-class part after its start-up calibration:
# gyroscope noise 0.005-0.01 deg/s/sqrt(Hz) over a ~250 Hz bandwidth, a turn-on bias of a few
# tenths of a degree per second; accelerometer noise 300-500 ug/sqrt(Hz), bias a few mg.
# Noise levels are per reading (RMS), biases constant per axis.
imu:
  gyro_bias_rad_s: [-0.006, 0.006]
  gyro_noise_std_rad_s: [0.0015, 0.003]
  accel_bias_m_s2: [-0.04, 0.04]
  accel_noise_std_m_s2: [0.04, 0.08]

# The rubber end-effectors (thesis 1.3: spherical rubber end-effectors; radius from the URDF).
# Modelled as solid rubber balls (Hertz contact, see ubot5_sim/contact_model.py): Shore A
# 40-60, i.e. Young's modulus 1.7-3.6 MPa by Gent's relation, nearly incompressible, a
# coefficient of restitution of 0.6-0.8 at low speed (solid rubber balls dropped on a hard
# floor). One ball per arm, drawn from the seed on a stream of its own. PyBullet's linear
# contact spring is matched to the Hertz peak force of a reference impact: the arm's
# reflected mass at the end-effector (order 1 kg) at the maze's bump speeds (0.1-0.3 m/s);
# the damper gives the restitution for that mass.
end_effector_rubber:
  youngs_modulus_pa: [1.7e+6, 3.6e+6]
  poisson_ratio: 0.5
  restitution: [0.6, 0.8]
  reference_mass_kg: 1.0
  reference_speed_m_s: 0.25
