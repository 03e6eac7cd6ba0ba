#!/usr/bin/env bash
# The main demo: the simulated uBot-5 with its arms moving through a posture sequence.
#   scripts/demo.sh [--duration SECONDS]     (default: until Ctrl-C)
# scripts/demo.sh grasp [--rtf F] [--seed N]: one grasp by probing (scripts/demo_grasp.sh)
# scripts/demo.sh maze [--seed N] [--rtf F] [--lockstep S] [--time-limit S] [--careful]
#   [--out DIR]: one random maze crossed by touch through the full node graph over DDS (see
#   --help of it)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
duration=0
scenario=postures
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="$2"; shift 2 ;;
    postures) scenario=postures; shift ;;
    grasp) shift; exec "$root/scripts/demo_grasp.sh" "$@" ;;
    maze)
      shift
      set +u
      # shellcheck source=/dev/null
      source "$root/scripts/env.sh"
      set -u
      exec python -m ubot5_experiments.maze.demo "$@" ;;
    -h|--help) sed -n '2,6p' "$0"; exit 0 ;;
    *) echo "unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
set +u
# shellcheck source=/dev/null
source "$root/scripts/env.sh"
set -u
logs="${UBOT5_LOG_DIR:-$root/results/demo_logs}"
mkdir -p "$logs"

# shellcheck source=/dev/null
source "$root/scripts/lib/processes.sh"

echo "[demo] starting the simulator (log: $logs/sim.log)"
start_background "$logs/sim.log" "$root/scripts/sim.sh"
wait_for_simulator demo "$logs/sim.log"
echo "[demo] simulator up; starting the posture sequence (log: $logs/posture_player.log)"
start_background "$logs/posture_player.log" ros2 run ubot5_driver posture_player \
  --ros-args --params-file "$(share ubot5_driver)/config/posture_player.yaml"
cat <<MSG

[demo] The arms are moving. In another terminal (after 'source scripts/env.sh') try:
         ros2 topic echo /joint_states --once
         ros2 topic echo /motor_currents          # effort = measured motor current [A]
         ros2 topic hz /joint_states
         ros2 service call /sim/apply_endpoint_force ubot5_interfaces/srv/ApplyEndpointForce \\
           "{arm: right, force_n: {z: -4.0}, duration_s: 2.0, enable: true}"
       Ctrl-C stops the demo.
MSG
tail -n +1 -f "$logs/posture_player.log" &
pids+=($!)
if [ "$duration" != 0 ]; then
  sleep "$duration"
else
  wait "${pids[0]}"
fi
