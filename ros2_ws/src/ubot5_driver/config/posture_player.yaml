# ubot5_driver posture_player: moves the arms through a posture sequence (the demo).
# Angles [rad]; arm conventions in urdf/generate_ubot5_urdf.py (elbow -pi/2 = straight).
posture_player:
  ros__parameters:
    rate_hz: 100.0
    loop: true
    start_timeout_s: 10.0
    sequence_file: ""   # empty: the sequence below
    joints: [""]        # empty: every *_arm_* joint in joint_states
