# Parameters of ubot5_planner's navigator_node
# (ros2 run ubot5_planner navigator_node --ros-args --params-file ...).
navigator_node:
  ros__parameters:
    cruise_speed_m_s: 0.2         # speed where the way ahead was driven before [m/s]
    explore_speed_m_s: 0.045      # speed where it was not (impact force ~ speed) [m/s]
    explore_turn_rate_rad_s: 0.3  # turn rate limit there (end-effector sweep) [rad/s]
    explore_min_turn_radius_m: 0.0  # ... and no tighter a curve there (0: off) [m]
    side_touch_force_n: 0.0   # a sphere pressed from outside this much: no turn that way (0: off) [N]
    side_touch_clear_m: 0.45  # ... for this much forward travel [m]
    side_touch_slide_window_s: 0.0  # ... a sphere sliding over this window: the force across the slide (0: as sensed) [s]
    driven_ahead_m: 0.4           # the way ahead: this far along the heading ... [m]
    driven_tolerance_m: 0.1       # ... each point this close to the path driven [m]
    turn_gain_per_s: 1.5          # turn rate = gain x heading error [1/s]
    max_turn_rate_rad_s: 0.8
    turn_in_place_rad: 0.7        # turn in place beyond this heading error [rad] ...
    resume_drive_rad: 0.25        # ... until it is below this [rad]
    turn_in_place_rate_rad_s: 0.3
    turn_commit_rad: 3.141592653589793  # keep the turn direction above this error [rad] (pi: off)
    turn_stall_s: 3.0             # a turn in place gaining < turn_stall_rad in this long is
    turn_stall_rad: 0.05          # blocked: turn the other way, then back up (0 s: off)
    linear_accel_m_s2: 0.4        # speed reference ramp [m/s^2]
    backup_distance_m: 0.15       # reverse this far after a bump [m]
    backup_speed_m_s: 0.1
    backup_turn_gain_per_s: 1.5   # turn to face downhill while reversing (0: straight) [1/s]
    backup_max_turn_rate_rad_s: 0.3  # ... at most this fast; turn in place where it turned [rad/s]
    turn_clearance_m: 0.34        # ... and on until walls felt are this far (turn sweep) [m]
    max_backup_distance_m: 0.35   # ... but never further [m]
    drive_stall_s: 1.5            # driving that gains < 1 cm in this long is a bump (stall) [s]
    stall_attribution_n: 0.5      # ... put at the end-effector whose sensed force changed this
                                  # much over it (compliance_state; 0: off) [N]
    base_frame_id: base_link      # frame of the stall contact events it sends
    backup_stall_s: 2.0           # ... and stop when blocked behind (< 1 cm in this long) [s]
    approach_speed_m_s: 0.2       # speed near walls felt before (= cruise: no slow-down) [m/s]
    approach_distance_m: 0.5      # "near" [m]
    lookahead_m: 0.2              # head for the path point this far ahead [m]
    goal_tolerance_m: 0.15
    control_rate_hz: 50.0
    use_compliance: true          # compliance_controller_node's {arm}/set_control_mode
    bumper_posture_file: ""       # empty: ubot5_force's config/bumper_posture.yaml
    service_timeout_s: 2.0
    sweep_period_s: 0.0           # arms sweep sideways across the body front while exploring
                                  # [s] (0: off; 4 s covers the chassis front: see README)
    sweep_inner_y_m: 0.04         # ... end-effector centre from the centre line, innermost [m]
    sweep_outer_y_m: 0.19         # ... outermost [m] (0 period: no sweep)
    sweep_ahead_x_m: 0.0          # ... centres this far ahead while sweeping [m] (0: posture's)
    sweep_reversal_s: 0.0         # ... 0: a cosine; > 0: constant speed, reversing in this long [s]
    contact_sources: ""          # ContactEvent sources taken as bumps, comma-separated ("": all)
    rearm_contacts: false        # call the compliance controller's rearm_contacts after each re-plan
