# Where the arms wait before a grasp (joint positions [rad]; the demo and the DDS test command
# it on joint_position_commands, the in-process experiment starts the simulator in it).
# The end-effectors rest at (0.21, +-0.22, 0.48) m in the base frame, beside and behind a
# bucket on the simulator's pedestal, and the arm is in the posture family that squeezes
# hardest at the bucket's sides (tilt up, pan out, twist in: the compliance controller keeps
# the redundant degree of freedom where endpoint moves start).
ready_posture:
  left_arm_tilt_joint: 0.45
  left_arm_pan_joint: 0.65
  left_arm_twist_joint: -0.3
  left_arm_elbow_joint: 0.4
  right_arm_tilt_joint: 0.45
  right_arm_pan_joint: 0.65
  right_arm_twist_joint: -0.3
  right_arm_elbow_joint: 0.4
