# Parameters of ubot5_grasp's grasp node (ros2 run ubot5_grasp grasp --ros-args
# --params-file install/ubot5_grasp/share/ubot5_grasp/config/grasp.yaml).
# Units in the names: [m], [m/s], [N], [s], [rad]; base frame (REP 103/105).
grasp:
  ros__parameters:
    control_rate_hz: 50.0        # grasp machine steps [Hz]
    base_frame_id: base_link
    second_goal_policy: reject   # a goal while one runs: reject | preempt
    use_force_normals: true      # {arm}_arm/wrench_filtered for the force normal
    max_input_age_s: 0.5         # older compliance states pause the grasp [s]
    payload_service: balance/set_payload  # a goal's object_mass_kg goes here from the lift on ('' = never)
    payload_ramp_s: 1.0          # the held mass ramps into the balance model over this [s]
    payload_move_threshold_m: 0.02  # the hands moved this far re-send the mass's point [m]
    default_center_m: [0.23, 0.0, 0.495]
    approach_half_width_m: 0.25
    grasp_height_fraction: 0.2
    probe_speed_m_s: 0.04
    touch_deflection_m: 0.006
    probe_deflection_m: 0.012
    max_probe_travel_m: 0.22
    approach_clearance_m: 0.03
    settle_s: 0.3
    push_force_n: 6.0
    push_force_max_n: 7.5
    max_extra_pushes: 1
    push_ramp_s: 0.5
    push_hold_s: 0.0
    push_settle_s: 0.3
    push_count: 3                # recorded after the 2nd and 3rd (as the thesis); 2: 1st, 2nd
    push_preload_m: 0.006        # inward deflection held while pushing (0: as probed) [m]
    push_reversal: direct        # or tangent, relax, balance (README: "When the bucket moves")
    normal_source: chord
    min_chord_m: 0.01
    sphere_radius_m: 0.04
    residual_threshold: 0.006
    max_probes: 8
    step_gain: 1.2
    max_step_rad: 0.4363323129985824  # 25 deg
    retract_speed_m_s: 0.08
    retract_tolerance_m: 0.015
    max_replan_shift_m: 0.12
    squeeze_delay_s: 0.0         # hands held this long before the squeeze [s]
    squeeze_force_n: 18.0
    squeeze_speed_m_s: 0.06
    max_squeeze_travel_m: 0.15
    lift_height_m: 0.07
    lift_speed_m_s: 0.05
    lift_takeup_speed_m_s: 0.0     # 0: lift_speed_m_s until the object left its support
    liftoff_rise_m: 0.005
    max_extra_lift_m: 0.06
    hold_s: 5.0
    lost_compression_fraction: 0.35
    release_clearance_m: 0.04
    move_timeout_s: 6.0
    mode_timeout_s: 5.0
    approach_timeout_s: 15.0
    push_timeout_s: 4.0
    lift_timeout_s: 10.0
