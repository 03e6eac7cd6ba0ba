# uBot-5 actuators and transmissions: the nominal (datasheet) values that the robot's own
# software may know. The URDF cannot hold these, so this is their one home.
# Sources: thesis 2.4 / 2.4.1 (eta = 0.70, current-sense 377 uA/A +-13.8 % (25 C) / +-20.5 %,
# 12-bit ADC 1.6 mA/LSB, continuous ratings tilt 5 A, others 1.4 A, H-bridge 3 A continuous).
# Motor constants and reductions are not given by the thesis: plausible coreless-motor values
# chosen so that an 8 N endpoint load stays within the H-bridge's 3 A on every joint.
# Units: torque constant [N m/A], reductions [-], currents [A], thermal resistance [K/W],
# thermal time constant [s], temperatures [C], winding resistance [ohm].
defaults:
  gearhead_efficiency: 0.70
  hbridge_continuous_current_a: 3.0
  current_sense_gain_ua_per_a: 377.0
  current_sense_tolerance_25c: 0.138
  current_sense_tolerance_full_range: 0.205
  sense_resistor_tolerance: 0.01
  adc_lsb_a: 0.0016
  ambient_temperature_c: 25.0
joints:
  left_wheel_joint:  &wheel
    motor_torque_constant_nm_per_a: 0.0302
    gearhead_reduction: 19.0
    pulley_reduction: 1.0
    transmission: gear
    continuous_current_a: 3.0
    winding_resistance_ohm: 1.2
    winding_thermal_resistance_k_per_w: 6.0
    winding_thermal_time_constant_s: 30.0
    max_winding_temperature_c: 125.0
  right_wheel_joint: *wheel
  trunk_joint:
    motor_torque_constant_nm_per_a: 0.0259
    gearhead_reduction: 84.0
    pulley_reduction: 2.0
    transmission: belt
    continuous_current_a: 1.4
    winding_resistance_ohm: 2.3
    winding_thermal_resistance_k_per_w: 8.0
    winding_thermal_time_constant_s: 25.0
    max_winding_temperature_c: 125.0
  left_arm_tilt_joint: &tilt
    motor_torque_constant_nm_per_a: 0.0259
    gearhead_reduction: 43.0
    pulley_reduction: 3.0
    transmission: cable
    continuous_current_a: 5.0
    winding_resistance_ohm: 0.6
    winding_thermal_resistance_k_per_w: 3.5
    winding_thermal_time_constant_s: 35.0
    max_winding_temperature_c: 125.0
  left_arm_pan_joint: &pan
    motor_torque_constant_nm_per_a: 0.0134
    gearhead_reduction: 84.0
    pulley_reduction: 2.0
    transmission: belt
    continuous_current_a: 1.4
    winding_resistance_ohm: 2.9
    winding_thermal_resistance_k_per_w: 9.0
    winding_thermal_time_constant_s: 20.0
    max_winding_temperature_c: 125.0
  left_arm_twist_joint: &twist
    motor_torque_constant_nm_per_a: 0.0134
    gearhead_reduction: 84.0
    pulley_reduction: 1.5
    transmission: belt
    continuous_current_a: 1.4
    winding_resistance_ohm: 2.9
    winding_thermal_resistance_k_per_w: 9.0
    winding_thermal_time_constant_s: 20.0
    max_winding_temperature_c: 125.0
  left_arm_elbow_joint: &elbow
    motor_torque_constant_nm_per_a: 0.0134
    gearhead_reduction: 84.0
    pulley_reduction: 2.0
    transmission: cable
    continuous_current_a: 1.4
    winding_resistance_ohm: 2.9
    winding_thermal_resistance_k_per_w: 9.0
    winding_thermal_time_constant_s: 20.0
    max_winding_temperature_c: 125.0
  right_arm_tilt_joint: *tilt
  right_arm_pan_joint: *pan
  right_arm_twist_joint: *twist
  right_arm_elbow_joint: *elbow
