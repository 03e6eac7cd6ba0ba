# A contact sensed at an end-effector: the endpoint force, or the deflection of a compliant
# end-effector, crossed its threshold.
# header.stamp: when it was sensed; header.frame_id: the frame of the vectors below.
std_msgs/Header header
# "left" or "right".
string arm
# "force" or "deflection": which threshold was crossed.
string source
# Estimated contact point (end-effector surface) [m].
geometry_msgs/Point contact_point
# Unit contact normal, pointing from the contact into the end-effector (away from the object).
geometry_msgs/Vector3 contact_normal
# Sensed endpoint force [N] and its magnitude [N].
geometry_msgs/Vector3 force_n
float64 force_magnitude_n
# Endpoint deflection from the compliant controller's equilibrium [m]; 0 when not compliant.
float64 deflection_m
