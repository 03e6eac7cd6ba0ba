# Parameters of ubot5_planner's planner_node
# (ros2 run ubot5_planner planner_node --ros-args --params-file ...).
planner_node:
  ros__parameters:
    size_x_m: 5.0              # the thesis's grid: 5 m x 5 m ...
    size_y_m: 5.0
    resolution_m: 0.0666666667 # ... of 75 x 75 cells [m]
    origin_x_m: -2.5           # lower-left corner in the grid frame [m]
    origin_y_m: -2.5
    grid_frame_id: odom        # odometry and paths (and the grid without border_localization)
    map_frame_id: map          # the grid with border_localization
    border_localization: false # bumps on the grid's border correct the odometry
    border_inset_m: 0.025      # border walls' inner face inside the grid's edge [m]
    border_match_distance_m: 0.3  # a bump this close to that face is on the border [m]
    base_frame_id: base_link
    footprint_radius_m: 0.27   # bump ellipse: semi-minor axis (dilation) [m]
    patch_half_length_m: 0.25  # ... semi-major = this + footprint radius [m]
    no_path_patch_half_length_m: 0.0  # no path: all bumps again with this patch (< 0: off) [m]
    repeat_growth_m: 0.0       # a bump where the grid had one: footprint grown by this (0: off) [m]
    repeat_growth_max_m: 0.16  # ... up to this much [m]
    goal_x_m: .nan             # initial goal (NaN: set one with planner/set_goals)
    goal_y_m: .nan
    path_rate_hz: 2.0          # streamline from the latest odometry pose [Hz]
    contact_sources: ""          # ContactEvent sources taken as bumps, comma-separated ("": all)
