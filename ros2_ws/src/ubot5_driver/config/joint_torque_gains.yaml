# Per-joint effective current-to-torque gain multipliers of the motor model (ubot5_driver
# motor_model / gain_calibration): joint torque = gain * eq. 2.2 (Kt I Rg Rp / eta, nominal
# values). This default file is uncalibrated (all 1.0); gain_calibration.save_gains writes a
# fitted one (the slope of thesis Figure 2.1, or stiction-routine breakaways) with fit stats.
joint_torque_gains:
  produced_by: "default: nominal datasheet values, not calibrated"
  created: null
  nominal_efficiency: 0.7
  joints:
    left_arm_tilt_joint: {gain: 1.0, method: nominal, samples: 0}
    left_arm_pan_joint: {gain: 1.0, method: nominal, samples: 0}
    left_arm_twist_joint: {gain: 1.0, method: nominal, samples: 0}
    left_arm_elbow_joint: {gain: 1.0, method: nominal, samples: 0}
    right_arm_tilt_joint: {gain: 1.0, method: nominal, samples: 0}
    right_arm_pan_joint: {gain: 1.0, method: nominal, samples: 0}
    right_arm_twist_joint: {gain: 1.0, method: nominal, samples: 0}
    right_arm_elbow_joint: {gain: 1.0, method: nominal, samples: 0}
