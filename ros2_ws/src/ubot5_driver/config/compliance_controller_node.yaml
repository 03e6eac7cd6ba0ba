# ubot5_driver compliance_controller_node: compliant end-effectors (virtual springs, thesis
# 5.2.2) and endpoint position control (Appendix B) of both arms (issue 5).
# Units in the names: [N/m], [N s/m], [N], [m], [m/s], [s], [A/rad], [1/s].
compliance_controller_node:
  ros__parameters:
    arms: [left, right]
    base_frame: base_link          # targets and published vectors
    calibration_file: ""           # empty: config/joint_torque_gains.yaml
    gravity_source: model          # model (Pinocchio at the present posture) | sensed (thesis)
    # Springs: radial (horizontal), vertical soft above / stiff below the equilibrium.
    radial_stiffness_n_per_m: 250.0
    vertical_stiffness_up_n_per_m: 250.0
    vertical_stiffness_down_n_per_m: 800.0
    horizontal_damping_n_s_per_m: 25.0   # the servo adds no damping in current mode
    vertical_damping_n_s_per_m: 25.0
    max_force_n: 25.0
    equilibrium_speed_m_s: 0.10
    # Endpoint position control (pseudo-inverse Jacobian steps + null-space posture term).
    endpoint_speed_m_s: 0.10
    endpoint_time_constant_s: 0.10
    null_space_gain_per_s: 2.0
    target_tolerance_m: 0.005
    blend_s: 0.10                  # mode switches blend the current over this time
    watchdog_timeout_s: 0.05       # joint states / currents older than this: hold
    watchdog_period_s: 0.01
    age_reference: receipt         # receipt (wall time since arrival) | clock (node clock -
                                   # stamp: with use_sim_time against a loaded simulator)
    current_limit_fraction: 1.0    # of the continuous rating (5 A tilt, 1.4 A others)
    hold_stiffness_a_per_rad: [120.0, 150.0, 80.0, 120.0]  # servo position kp (servo_gains)
    # Friction compensation (fractions of the calibrated static friction, stiction_nm).
    friction_compensation_fraction: 0.9   # at rest, in the spring torque's direction
    coulomb_compensation_fraction: 0.6    # moving, in the direction of motion
    yield_bias_n: 0.0                     # at rest, lean the compensation as if pushed this
                                          # much along yield_direction [N] (README)
    yield_direction: [-1.0, 0.0, 0.0]     # base frame: the way the end-effector gives way
    null_space_stiffness_nm_per_rad: 0.0  # compliant: null-space joint spring to the posture
                                          # (the elbow's drift while sweeping) [N m/rad]
    # Deflection contacts (thesis 6: 2 cm between equilibrium and end-effector).
    deflection_contact_on_m: 0.02
    deflection_contact_off_m: 0.01
    contact_min_interval_s: 0.5
    end_effector_radius_m: 0.04
    contact_sliding_window_s: 0.0  # > 0: a sliding end-effector's normal is the force
                                  # across its slide over this window [s]
    contact_sliding_min_m: 0.005   # least slide over the window [m]
    contact_max_friction_angle_deg: 60.0  # largest turn of the normal [deg]
    position_refresh_s: 0.5        # watchdog hold: resend this often
    # Gravity on a tilting base (the IMU; the same filter as the force estimator's).
    gravity_from_tilt: true        # the arms' gravity torques follow the IMU tilt
    gravity_update_rad: 0.002      # re-evaluate the model's gravity beyond this tilt change [rad]
    tilt_correction_gain_1_s: 2.0  # tilt filter: accelerometer correction [1/s]
    tilt_bias_gain_1_s2: 0.5       # tilt filter: gyro-bias learning [1/s^2]
    wheel_radius_m: 0.10           # the axle's acceleration from the wheel encoders [m]
    wheel_joints: [left_wheel_joint, right_wheel_joint]  # [] = no acceleration correction
