# The compliance controller's state for one arm, published at the control rate.
# header.stamp: the sensor stamp the state was computed from; header.frame_id: the base frame
# of every vector below.
std_msgs/Header header
# "left" or "right".
string arm
# "hold" (joint position hold), "compliant" (virtual springs) or "endpoint" (endpoint
# position control).
string mode
# False while the watchdog holds the arm because joint states or currents are stale.
bool inputs_fresh
# Virtual-spring equilibrium [m] and where it is moving at the set speed [m].
geometry_msgs/Point equilibrium_point
geometry_msgs/Point equilibrium_target
# Measured end-effector position (from the encoders) [m].
geometry_msgs/Point endpoint_position
# End-effector position minus equilibrium [m].
geometry_msgs/Vector3 deflection_m
# Force the virtual springs command at the end-effector [N].
geometry_msgs/Vector3 spring_force_n
# Force-profile term (ApplyForceProfile) [N].
geometry_msgs/Vector3 profile_force_n
bool profile_active
# The equilibrium (compliant) or the endpoint (endpoint mode) has reached its target.
bool target_reached
