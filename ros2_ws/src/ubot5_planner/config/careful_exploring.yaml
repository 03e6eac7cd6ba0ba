# Careful exploring: an overlay for the maze's node graph that tries to meet walls with the
# end-effector spheres only (README, maze: "Careful exploring": over the 20 mazes 18 / 20
# arrived within 3600 s, median path ratio 1.61, no body contact, mean peak force 7.9 N).
# The arms sweep across the body front while the way ahead is new, and the robot creeps
# there so that each sweep comes back before the body has advanced by the sphere's lead over
# the forearm, on curves wide enough that the arms' sides stay in the strip the spheres
# swept. Crossings take ~7x longer.
# Pass it after each node's own file:
#   ros2 run ubot5_planner navigator_node --ros-args --params-file <navigator_node.yaml>
#       --params-file <this file>    (the same for the two other nodes below)
navigator_node:
  ros__parameters:
    explore_speed_m_s: 0.0065  # where the way is new [m/s]: 0.05 m while a sphere is away
                               # from its outer end (7.6 s)
    explore_min_turn_radius_m: 1.5  # turn rate there <= 0.0043 rad/s: the arms' sides stay
                                    # inside the strip the spheres swept [m]
    drive_stall_s: 5.0        # 1 cm of progress takes 1.5 s at that speed [s]
    sweep_period_s: 8.64      # sideways 0.04 m/s (2 x 0.15 m / (8.64 - 1) s) [s]
    sweep_reversal_s: 1.0     # at constant speed across, reversing in 1 s [s]
    sweep_ahead_x_m: 0.22     # sphere centres ahead of base_link while sweeping [m]
    side_touch_force_n: 2.5   # a sphere pressed from its outer side (the free sweep reads
                              # <= 1 N there): no turn toward that side for 0.45 m [N]
    side_touch_slide_window_s: 0.5  # ... but a sphere sliding along what it touches counts
                                    # the force across the slide: friction is no side push [s]
compliance_controller_node:
  ros__parameters:
    null_space_stiffness_nm_per_rad: 1.0  # the elbow holds its posture while sweeping [N m/rad]
    contact_sliding_window_s: 0.5  # a sphere swept along a wall: friction tilts the force
                                   # 27-55 deg; the normal is taken across the slide [s]
force_estimator_node:
  ros__parameters:
    contact_on_threshold_n: 5.0  # the sweep's own lag reads as ~3 N [N]
planner_node:
  ros__parameters:
    border_localization: true  # bumps on the grid's border correct the odometry: the
                               # crossings are long enough to drift (maze 0: 0.28 m)
