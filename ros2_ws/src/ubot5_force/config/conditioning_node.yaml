# Parameters of ubot5_force's conditioning_node (get_sensing_posture service).
# Run: ros2 run ubot5_force conditioning_node --ros-args --params-file <this file>
conditioning_node:
  ros__parameters:
    urdf_path: ""                  # empty = ubot5_description's URDF
    resolution_rad: 0.0872664626   # 5 deg: default grid step when a request gives 0
    max_configurations: 30000000   # refuse finer grids than this many configurations
    min_singular_value: 0.01       # [m/rad] velocity/bumper searches skip near-singular postures
    bumper:
      min_height_above_ground_m: 0.30   # end-effector centre above the ground
      max_height_above_shoulder_m: 0.0  # ... and not above the shoulder (>= 0.4 lifts it)
      front_margin_m: 0.05              # at least this far ahead of the body's front
      max_ahead_m: 0.25                 # at most this far ahead of it
      pan_rad: 0.0                      # fixed pan in the bumper search
      twist_rad: 0.1                    # fixed twist: 0.1 rad outward (thesis 5.3)
      force_weight: 0.5                 # hybrid score max((F/F*)^(2w), (V/V*)^(2(1-w)))
