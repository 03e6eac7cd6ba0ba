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
    max_input_age_s: 0.05        # older inputs never produce a wrench [s]
    input_queue_depth: 25        # samples kept per input topic while busy (best effort)
    age_reference: inputs        # inputs | clock (clock: use with use_sim_time true)
    gains_file: ""               # "" = ubot5_driver's config/joint_torque_gains.yaml if installed
    stats_period_s: 10.0         # log processing-time statistics this often [s]; 0 = never
    base_frame_id: base_link
    executor: events             # events (EventsExecutor, low latency) | single
