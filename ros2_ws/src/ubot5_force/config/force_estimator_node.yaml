# Parameters of ubot5_force's force_estimator_node
# (ros2 run ubot5_force force_estimator_node --ros-args --params-file ...).
force_estimator_node:
  ros__parameters:
    method: project              # project | baseline (the thesis: eq. 2.2 nominal, plain pinv)
    use_momentum_observer: false # project: generalized-momentum observer (moving arms)
    observer_gain_per_s: 50.0    # observer bandwidth K [1/s]
    damping_m: 0.02              # maximum damped-least-squares lambda [m]
    singular_threshold_m: 0.04   # damping below this smallest singular value of J [m]
    dead_band_n: 0.0             # |f| below this reads 0 [N]
    filter_cutoff_hz: 5.0        # first-order low-pass of */wrench_filtered [Hz]
    contact_on_threshold_n: 3.0  # contact event when |filtered f| reaches this [N]
    contact_off_threshold_n: 1.5 # ... and re-armed below this [N]
    contact_min_interval_s: 0.5  # at most one event per arm this often [s]
    end_effector_radius_m: 0.04  # rubber sphere radius [m]
    contact_sliding_window_s: 0.0  # > 0: a sliding end-effector's normal is the force
                                  # across its slide over this window [s]
    contact_sliding_min_m: 0.005   # least slide over the window [m]
    contact_max_friction_angle_deg: 60.0  # largest turn of the normal [deg]
    max_input_age_s: 0.05        # older inputs never produce a wrench [s]
    input_queue_depth: 25        # samples kept per input topic while busy (best effort)
    age_reference: inputs        # inputs | clock (clock: use with use_sim_time true)
    gains_file: ""               # "" = ubot5_driver's config/joint_torque_gains.yaml if installed
    stats_period_s: 10.0         # log processing-time statistics this often [s]; 0 = never
    base_frame_id: base_link
    gravity_frame_id: base_stabilized  # {arm}_arm/wrench_gravity: base_link without roll/pitch
    max_tilt_age_s: 0.05         # no gravity-aligned wrench without an IMU tilt this close [s]
    tilt_correction_gain_1_s: 2.0  # tilt filter: accelerometer correction [1/s]
    tilt_bias_gain_1_s2: 0.5     # tilt filter: gyro-bias learning [1/s^2]
    wheel_radius_m: 0.10         # the axle's acceleration from the wheel encoders [m]
    wheel_joints: [left_wheel_joint, right_wheel_joint]  # [] = no acceleration correction
    gravity_from_tilt: true      # model gravity follows the IMU tilt
    gravity_update_rad: 0.002    # re-evaluate the model's gravity beyond this tilt change [rad]
    executor: events             # events (EventsExecutor, low latency) | single
