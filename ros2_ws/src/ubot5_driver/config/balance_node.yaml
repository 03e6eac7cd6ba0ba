# Parameters of ubot5_driver's balance_node (issue 8): LQR balance on the wheeled inverted
# pendulum derived from the URDF for the current arm posture; tracks cmd_vel.
# ros2 run ubot5_driver balance_node --ros-args --params-file <this file>
# Units in the names: [Hz], [m], [rad], [m/s], [rad/s], [N m], [A], [s].
balance_node:
  ros__parameters:
    current_topic: joint_current_commands  # straight to the motors (see balance_node.py)
    rate_hz: 500.0                 # control rate = IMU rate
    posture_rate_hz: 20.0          # arm posture -> pendulum model and gains
    state_rate_hz: 50.0            # balance/state
    # LQR weights (1 / tolerance^2)
    position_tolerance_m: 0.3
    pitch_tolerance_rad: 0.05
    speed_tolerance_m_s: 0.3
    pitch_rate_tolerance_rad_s: 0.5
    torque_tolerance_nm: 1.5
    position_integral_tolerance_m_s: 0.3  # integral of x - x_ref: finds unmodelled loads
    max_integral_lean_rad: 0.3
    max_load_lean_rad: 0.3       # bound of the sensed-load feed-forward lean [rad] (core only)
    yaw_tolerance_rad: 0.2
    yaw_rate_tolerance_rad_s: 0.5
    yaw_torque_tolerance_nm: 0.5
    # references
    max_speed_m_s: 1.0
    max_turn_rate_rad_s: 2.0
    max_acceleration_m_s2: 0.6
    max_jerk_m_s3: 1.5
    speed_approach_gain_1_s: 2.0
    max_angular_acceleration_rad_s2: 3.0
    max_position_error_m: 0.3
    max_yaw_error_rad: 0.5
    command_timeout_s: 0.5
    # motors and falls
    max_wheel_current_a: 3.0
    blend_velocity_rad_s: 0.5
    fall_pitch_rad: 0.5
    fall_time_s: 0.05
    leaning_pitch_rad: 0.1        # leaning on an obstacle: this far from the equilibrium,
    leaning_speed_m_s: 0.05       # the axle still, the wheels at the current limit,
    leaning_time_s: 2.0           # for this long: reported (state "leaning")
    # pitch estimator (complementary filter with gyro-bias learning)
    estimator_correction_gain_1_s: 2.0
    estimator_bias_gain_1_s2: 0.5
    posture_tolerance_rad: 0.01
    payload_mass_tolerance_kg: 0.03
    payload_position_tolerance_m: 0.01
    # balance/set_payload bounds (a held object in the pendulum model)
    max_payload_kg: 5.0
    max_payload_distance_m: 1.0    # from the axle
    max_payload_ramp_s: 10.0
    load_observer_gain_1_s: 10.0   # external-load observer bandwidth (balance/state load_*) [1/s]
