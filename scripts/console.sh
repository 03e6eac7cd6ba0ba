#!/usr/bin/env bash
# The operator console: a web page to watch and steer the robot (ubot5_console console_node).
#   scripts/console.sh [--stack [--sim-mode MODE]] [ROS arguments...]
# Prints the page's URL (default http://localhost:8090/). ROS arguments go to the node, e.g.
#   scripts/console.sh -p port:=8091        scripts/console.sh -p host:=0.0.0.0
# --stack also starts the simulated robot and the nodes whose data the page shows (simulator,
# motor interface, force estimator, and the compliance controller, planner and navigator where
# installed), with logs in results/console_logs/; Ctrl-C stops everything. --sim-mode: the
# simulator's mode (default drive: on its wheels, so Run moves it; stand: held in its stand).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
stack=0
sim_mode=drive
ros_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --stack) stack=1; shift ;;
    --sim-mode) sim_mode="$2"; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) ros_args+=("$1"); shift ;;
  esac
done
set +u
# shellcheck source=/dev/null
source "$root/scripts/env.sh"
set -u

# shellcheck source=/dev/null
source "$root/scripts/lib/processes.sh"

if [ "$stack" = 1 ]; then
  logs="${UBOT5_LOG_DIR:-$root/results/console_logs}"
  mkdir -p "$logs"
  echo "[console] starting the simulator in $sim_mode mode (log: $logs/sim.log)"
  start_background "$logs/sim.log" "$root/scripts/sim.sh" -p "mode:=$sim_mode"
  start_node() {  # package executable: started when installed, with its config file if any
    local exe
    exe="$(prefix "$1")/lib/$1/$2"
    [ -x "$exe" ] || { echo "[console] $1 $2 is not installed: not started"; return 0; }
    local params=()
    [ -f "$(share "$1")/config/$2.yaml" ] && params=(--ros-args --params-file "$(share "$1")/config/$2.yaml")
    echo "[console] starting $2 (log: $logs/$2.log)"
    start_background "$logs/$2.log" ros2 run "$1" "$2" "${params[@]}"
  }
  start_node ubot5_driver motor_interface_node
  start_node ubot5_force force_estimator_node
  start_node ubot5_driver compliance_controller_node
  start_node ubot5_planner planner_node
  start_node ubot5_planner navigator_node
fi

echo "[console] starting the operator console; it prints its URL when it listens"
ros2 run ubot5_console console_node --ros-args \
  --params-file "$(share ubot5_console)/config/console_node.yaml" "${ros_args[@]}" &
pids+=($!)
wait "${pids[-1]}"
