#!/usr/bin/env bash
# One bimanual grasp by probing (thesis chapter 6) through the full node graph over DDS:
# simulator (stand mode, the default bucket on its pedestal), motor interface (current
# gateway), compliance controller, force estimator and the grasp action server; the client
# prints Table 6.1 as the arms probe, then the result, and sets the bucket down again.
#   scripts/demo.sh grasp [--rtf FACTOR] [--seed N]     (or scripts/demo_grasp.sh ...)
# --rtf: the simulator's real-time factor (default 0.5: on a loaded 2-core machine a
# full-speed simulator outruns the controller's process and its current commands time out).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
rtf=0.5
seed=0
while [ $# -gt 0 ]; do
  case "$1" in
    --rtf) rtf="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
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

echo "[grasp demo] simulator (seed $seed, real-time factor $rtf; log: $logs/grasp_sim.log)"
start_background "$logs/grasp_sim.log" \
  "$root/scripts/sim.sh" -p "seed:=$seed" -p "real_time_factor:=$rtf"
wait_for_simulator "grasp demo" "$logs/grasp_sim.log"
echo "[grasp demo] motor interface, compliance controller, force estimator, grasp server"
start_background "$logs/grasp_gateway.log" ros2 run ubot5_driver motor_interface_node
start_background "$logs/grasp_compliance.log" ros2 run ubot5_driver compliance_controller_node \
  --ros-args --params-file "$(share ubot5_driver)/config/compliance_controller_node.yaml" \
  -p use_sim_time:=true -p age_reference:=clock -p current_limit_fraction:=2.0
start_background "$logs/grasp_estimator.log" ros2 run ubot5_force force_estimator_node \
  --ros-args --params-file "$(share ubot5_force)/config/force_estimator_node.yaml"
start_background "$logs/grasp_server.log" ros2 run ubot5_grasp grasp \
  --ros-args --params-file "$(share ubot5_grasp)/config/grasp.yaml"
for arm in left right; do
  if ! timeout 40 ros2 topic echo "/${arm}_arm/compliance_state" --once > /dev/null 2>&1; then
    echo "[grasp demo] no ${arm}_arm/compliance_state; the controller's log:" >&2
    cat "$logs/grasp_compliance.log" >&2
    exit 1
  fi
done
echo "[grasp demo] arms to the ready posture (config/ready_posture.yaml)"
ready="$(python -c "
from ubot5_grasp.ready_posture import load_ready_posture
p = load_ready_posture()
print('{name: [' + ', '.join(p) + '], position: [' + ', '.join(str(v) for v in p.values()) + ']}')")"
ros2 topic pub --once /joint_position_commands sensor_msgs/msg/JointState "$ready" > /dev/null
sleep 4
echo "[grasp demo] spawning the bucket (0.2032 m, 1.88 kg, on its pedestal)"
ros2 service call /sim/spawn_bucket ubot5_interfaces/srv/SpawnBucket "{}" > /dev/null
# The default bucket's centre in base_link: (0.23, 0, 0.43 + 0.125 - 0.11) m.
echo "[grasp demo] the grasp goal (server log: $logs/grasp_server.log)"
set +e
ros2 run ubot5_grasp grasp_client --center 0.23 0.0 0.445 --height 0.25 --release
code=$?
set -e
echo "[grasp demo] done (exit $code); logs in $logs"
exit "$code"
