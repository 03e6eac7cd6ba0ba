# Parameters of ubot5_sim's sim_node (ros2 run ubot5_sim sim_node --ros-args --params-file ...).
sim_node:
  ros__parameters:
    mode: stand                  # stand: base held fixed; drive: on wheels + casters; balance
    seed: 0                      # draws this robot's hardware errors (gain errors, friction)
    physics_rate_hz: 2000.0      # physics and on-board servo rate [Hz]
    publish_rate_hz: 500.0       # /joint_states, /motor_currents, /odom, /clock [Hz]
    truth_rate_hz: 100.0         # /sim/truth/* [Hz]
    real_time_factor: 1.0        # 0 = as fast as possible
    rtf_report_period_s: 10.0    # log the achieved real-time factor this often [s]
    current_command_timeout_s: 0.1
    cmd_vel_timeout_s: 0.5
    base_frame_id: base_link
    odom_frame_id: odom
    imu_frame_id: imu_link
    world_frame_id: world
    wall_thickness_m: 0.05
    wall_height_m: 0.8
    end_effector_contact_stiffness_n_per_m: 0.0  # 0: the seed's rubber balls (~3-6e4 N/m)
    end_effector_contact_damping_n_s_per_m: 0.0    # 0: from the rubber's restitution
    lockstep_timeout_s: 0.0      # > 0: wait for the controller's current command each sample (tests)
