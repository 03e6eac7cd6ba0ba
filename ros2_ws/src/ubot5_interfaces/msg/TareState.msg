# The tare of one arm: joint torques and positions recorded when the arm was tared.
# header.stamp: when the tare was taken; empty joint_names = never tared.
std_msgs/Header header
string arm
string[] joint_names
# Joint positions at the tare [rad].
float64[] positions_rad
# Joint torques from motor currents at the tare [N m] (current offsets times the motor model).
float64[] torques_nm
# Motor currents at the tare [A].
float64[] currents_a
# How long the tare waited for the readings to settle [s], and whether they did.
float64 settle_wait_s
bool settled
