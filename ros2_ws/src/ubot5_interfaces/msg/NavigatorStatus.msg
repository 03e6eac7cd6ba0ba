# The maze navigator's state, published on change and at 2 Hz.
std_msgs/Header header
# "idle", "driving", "turning", "bumped", "backing_up", "replanning", "arrived", "no_path",
# "stopped" or "error".
string state
uint32 bumps
# Odometry distance driven since start [m] and time since start [s].
float64 distance_m
float64 elapsed_s
string message
