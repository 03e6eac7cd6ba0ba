# ubot5_driver posture_player: moves the arms through a posture sequence (the demo).
# Angles [rad]; arm conventions in urdf/generate_ubot5_urdf.py (elbow -pi/2 = straight).
posture_player:
  ros__parameters:
    rate_hz: 100.0
    loop: true
    start_timeout_s: 10.0
    sequence_file: ""   # empty: the sequence below
    joints: [left_arm_tilt_joint, left_arm_pan_joint, left_arm_twist_joint, left_arm_elbow_joint,
             right_arm_tilt_joint, right_arm_pan_joint, right_arm_twist_joint, right_arm_elbow_joint]
