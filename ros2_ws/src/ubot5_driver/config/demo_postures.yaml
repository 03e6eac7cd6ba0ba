# The demo's posture sequence: joints not named keep their previous value.
postures:
  - name: reach forward
    move_s: 2.0
    hold_s: 1.0
    positions_rad: {left_arm_tilt_joint: 0.6, right_arm_tilt_joint: 0.6,
                    left_arm_elbow_joint: -0.3, right_arm_elbow_joint: -0.3}
  - name: arms out
    move_s: 2.0
    hold_s: 1.0
    positions_rad: {left_arm_pan_joint: 0.8, right_arm_pan_joint: 0.8,
                    left_arm_elbow_joint: 0.0, right_arm_elbow_joint: 0.0}
  - name: bumper posture
    move_s: 2.0
    hold_s: 1.0
    positions_rad: {left_arm_pan_joint: 0.0, right_arm_pan_joint: 0.0,
                    left_arm_twist_joint: 0.1, right_arm_twist_joint: 0.1,
                    left_arm_tilt_joint: 0.3, right_arm_tilt_joint: 0.3,
                    left_arm_elbow_joint: 0.4, right_arm_elbow_joint: 0.4}
  - name: wave right
    move_s: 1.5
    hold_s: 0.5
    positions_rad: {right_arm_tilt_joint: 2.4, right_arm_elbow_joint: 0.9,
                    right_arm_twist_joint: 0.0}
  - name: rest
    move_s: 2.5
    hold_s: 1.0
    positions_rad: {left_arm_tilt_joint: 0.0, right_arm_tilt_joint: 0.0,
                    left_arm_twist_joint: 0.0, right_arm_twist_joint: 0.0,
                    left_arm_elbow_joint: 0.0, right_arm_elbow_joint: 0.0}
