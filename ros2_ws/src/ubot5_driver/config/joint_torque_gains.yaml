joint_torque_gains:
  produced_by: scripts/experiment calibrate_gains --seed 0
  created: '2026-12-13T17:07:16+00:00'
  nominal_efficiency: 0.7
  joints:
    left_arm_tilt_joint:
      gain: 1.220764912704967
      driving_gain: 1.054657739192733
      current_scale: 1.1346757963926235
      efficiency: 0.6506355557966429
      stiction_nm: 0.8296057862637587
      r_squared: 0.999812722608123
      residual_rms_a: 0.006541794861967975
      samples: 70
    left_arm_pan_joint:
      gain: 1.1917397090277624
      driving_gain: 0.6477117510417935
      current_scale: 0.8785805675750001
      efficiency: 0.5160576530627067
      stiction_nm: 0.6559403492915007
      r_squared: 0.9968445693322794
      residual_rms_a: 0.05436145408099498
      samples: 70
    left_arm_twist_joint:
      gain: 1.1758244811310812
      driving_gain: 0.6464482195504299
      current_scale: 0.8718426706298537
      efficiency: 0.5190314364383967
      stiction_nm: 0.4360772523969193
      r_squared: 0.9999107823288735
      residual_rms_a: 0.0084709806520483
      samples: 70
    left_arm_elbow_joint:
      gain: 1.0363132386055909
      driving_gain: 0.8929027765881705
      current_scale: 0.9619391707202755
      efficiency: 0.6497624409490586
      stiction_nm: 0.45545654492697263
      r_squared: 0.9996628148456692
      residual_rms_a: 0.009663866124928713
      samples: 70
    right_arm_tilt_joint:
      gain: 1.0072608672925638
      driving_gain: 0.8541914829537777
      current_scale: 0.9275740692548188
      efficiency: 0.6446213384856738
      stiction_nm: 1.091810089375946
      r_squared: 0.9999463977229056
      residual_rms_a: 0.005026423982274934
      samples: 70
    right_arm_pan_joint:
      gain: 1.2872659044853465
      driving_gain: 0.7273903949865403
      current_scale: 0.9676491382295043
      efficiency: 0.5261961762526924
      stiction_nm: 0.6188945460219453
      r_squared: 0.9967298661788437
      residual_rms_a: 0.0475723909598716
      samples: 70
    right_arm_twist_joint:
      gain: 1.188647188106667
      driving_gain: 0.6427619277333305
      current_scale: 0.8740807502869766
      efficiency: 0.5147503240010834
      stiction_nm: 0.36447846149561114
      r_squared: 0.9998905512628762
      residual_rms_a: 0.008723672229396061
      samples: 70
    right_arm_elbow_joint:
      gain: 0.9709944312793947
      driving_gain: 0.8733933693506355
      current_scale: 0.9209017851843999
      efficiency: 0.6638876896335085
      stiction_nm: 0.49429003217965006
      r_squared: 0.9996783987741834
      residual_rms_a: 0.010024635686571385
      samples: 70
