# The balance controller's state (ubot5_driver balance_node), published at `state_rate_hz`.
std_msgs/Header header
# "waiting" (no sensor data yet), "balancing", "leaning" (on an obstacle: wheels at the current
# limit, the axle still), "fallen" (motors stopped) or "disabled".
string state
# Estimated body pitch [rad] (positive leaning forward, REP 103) and its rate [rad/s].
float64 pitch_rad
float64 pitch_rate_rad_s
# Pitch at which the body's centre of mass is above the axle, for the current arm posture.
float64 equilibrium_pitch_rad
# Estimated gyro bias about y [rad/s].
float64 gyro_bias_rad_s
# Axle speed [m/s] and turn rate [rad/s] from the encoders, and their references.
float64 speed_m_s
float64 turn_rate_rad_s
float64 speed_ref_m_s
float64 turn_rate_ref_rad_s
# Forward distance of the axle from its moving reference [m].
float64 position_error_m
# Wheel motor currents requested (left, right) [A]; true when the current limit was reached.
float64[2] wheel_currents_a
bool saturated
uint32 falls
# External load on the body from the controller's momentum observer (the posture's pendulum
# without a payload): forward force [N] and moment about the axle [N m], positive pitching
# forward, in gravity-aligned axes; low-passed at `load_observer_gain_1_s`. Model errors
# read as a steady part: compare with a reading where the load is known to be zero.
float64 load_force_n
float64 load_moment_nm
# Mass of the held object in the pendulum model [kg] (balance/set_payload; 0: none).
float64 payload_mass_kg
