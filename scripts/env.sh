# Source this file (bash or zsh): `source scripts/env.sh`.
# Sets up the project environment: the virtual environment (ROS 2 Jazzy wheels, PyBullet,
# Pinocchio), the ros2_ws overlay, the experiment and ros2 command paths, and
# ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless already set.
if [ -n "${BASH_SOURCE:-}" ]; then
  _ubot5_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
else
  _ubot5_root="$(cd "$(dirname "${(%):-%x}")/.." && pwd)"
fi
_ubot5_venv="${UBOT5_VENV:-$_ubot5_root/.venv}"
export UBOT5_ROOT="$_ubot5_root"

if [ -f "$_ubot5_venv/bin/activate" ]; then
  # shellcheck source=/dev/null
  VIRTUAL_ENV_DISABLE_PROMPT=1 . "$_ubot5_venv/bin/activate"
  if [ "${ROS_DISTRO:-}" != "jazzy" ] || [[ "${AMENT_PREFIX_PATH:-}" == *"$_ubot5_venv"* ]]; then
    # The wheels make the venv a ROS prefix.
    case ":${AMENT_PREFIX_PATH:-}:" in *":$_ubot5_venv:"*) ;; *)
      export AMENT_PREFIX_PATH="$_ubot5_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
    case ":${CMAKE_PREFIX_PATH:-}:" in *":$_ubot5_venv:"*) ;; *)
      export CMAKE_PREFIX_PATH="$_ubot5_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;; esac
  fi
else
  echo "scripts/env.sh: no virtual environment at $_ubot5_venv: run scripts/setup.sh" >&2
fi

if [ -f "$_ubot5_root/ros2_ws/install/local_setup.sh" ]; then
  # shellcheck source=/dev/null
  COLCON_CURRENT_PREFIX="$_ubot5_root/ros2_ws/install" . "$_ubot5_root/ros2_ws/install/local_setup.sh"
fi

for _ubot5_p in "$_ubot5_root/experiments" "$_ubot5_root/tools/ros2lite"; do
  case ":${PYTHONPATH:-}:" in *":$_ubot5_p:"*) ;; *)
    export PYTHONPATH="$_ubot5_p${PYTHONPATH:+:$PYTHONPATH}" ;; esac
done

# A real ros2cli takes precedence over the project's lightweight ros2 command.
if ! command -v ros2 >/dev/null 2>&1; then
  export PATH="$_ubot5_root/scripts/bin:$PATH"
fi

export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export PYTHONUNBUFFERED=1
# The nodes' matrices are small: a threaded BLAS only adds thread start-up and, on a loaded
# 2-core machine, made small solves 10-100x slower (seen in the planner and balance work).
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
unset _ubot5_root _ubot5_venv _ubot5_p
