#!/usr/bin/env bash
# Start the simulated uBot-5 (ubot5_sim sim_node) with its parameter file.
# Extra arguments are ROS arguments, e.g.: scripts/sim.sh -p seed:=3 -p real_time_factor:=0.0
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
set +u
# shellcheck source=/dev/null
source "$root/scripts/env.sh"
set -u
params="$(python -c 'from ament_index_python.packages import get_package_share_directory as d; print(d("ubot5_sim"))')/config/sim_node.yaml"
exec ros2 run ubot5_sim sim_node --ros-args --params-file "$params" "$@"
