# Sourced by the scripts that start a node graph (demo.sh, demo_grasp.sh, console.sh):
# background processes stopped with SIGINT when the script ends, the simulator's start-up
# check, and package share paths. Needs scripts/env.sh sourced first.

pids=()
# SIGINT first (the nodes shut down cleanly on it); a script's background jobs ignore SIGINT
# (e.g. a `tail -f`), so whatever still runs after 5 s gets SIGTERM.
stop_background() {
  local pid alive
  for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
  for _ in $(seq 50); do
    alive=0
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap stop_background EXIT INT TERM

# start_background LOG COMMAND...: run COMMAND in the background, output to LOG.
start_background() {
  local log="$1"
  shift
  "$@" > "$log" 2>&1 &
  pids+=($!)
}

# wait_for_simulator LABEL LOG: joint_states within 30 s, else print the log and exit 1.
wait_for_simulator() {
  if ! timeout 30 ros2 topic echo /joint_states --once > /dev/null 2>&1; then
    echo "[$1] the simulator did not come up; its log:" >&2
    cat "$2" >&2
    exit 1
  fi
}

share() { python -c "from ament_index_python.packages import get_package_share_directory as d; print(d('$1'))"; }
prefix() { python -c "from ament_index_python.packages import get_package_prefix as d; print(d('$1'))"; }
