# ubot5_driver motor_interface_node: taring, the stiction routine of thesis 3.2 and the
# winding-temperature model / thermal current limits of thesis 2.5.3 (issue 3).
# Units in the names: [s], [rad], [rad/s], [A], [A/s], [Hz].
motor_interface_node:
  ros__parameters:
    arms: [left, right]
    left_arm_joints: [""]       # empty: left_arm_{tilt,pan,twist,elbow}_joint
    right_arm_joints: [""]      # empty: right_arm_{tilt,pan,twist,elbow}_joint
    calibration_file: ""        # empty: config/joint_torque_gains.yaml (uncalibrated 1.0)
    max_input_age_s: 0.05       # sensor samples older than this (wall time) are stale
    status_rate_hz: 10.0        # motor_temperatures / motor_current_limits
    thermal_horizon_s: 5.0      # allowed current holds the winding under its limit this long
    # Tare: wait until every current's slope over the window is below the threshold and no
    # joint moves (the thesis waited 30 s; the simulated drift has 4-6 s time constants).
    tare_settle: true
    tare_max_wait_s: 30.0
    tare_window_s: 2.0
    tare_slope_threshold_a_per_s: 0.002
    tare_still_rad: 0.001
    tare_average_s: 0.2         # immediate tare (tare_settle false): mean over this window
    # Stiction routine (thesis 3.2: 0.003 rad of motion counts as breakaway).
    stiction_move_threshold_rad: 0.003
    stiction_ramp_rate_rad_s: 0.01
    stiction_settle_s: 0.8        # over DDS the lightly damped joints need it: 0.3 s left
                                  # breakaway currents off by up to ~0.1 A
    stiction_timeout_s: 10.0
