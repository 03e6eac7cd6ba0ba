#!/usr/bin/env bash
# All tests: the linter, unit tests of every package's ROS-free core, and integration tests
# over DDS (each test session on its own ROS_DOMAIN_ID, localhost discovery only).
# Extra arguments go to pytest (e.g. scripts/test.sh -k force -x).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
set +u
# shellcheck source=/dev/null
source scripts/env.sh
set -u
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${UBOT5_TEST_DOMAIN_ID:-$(( (RANDOM % 100) + 100 ))}"
export MPLBACKEND=Agg

echo "[test] ruff check"
ruff check .

echo "[test] pytest (unit + integration over DDS, ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
mapfile -t unit_dirs < <(ls -d ros2_ws/src/*/test tools/*/test urdf/test experiments/test 2>/dev/null)
python -m pytest -q "${unit_dirs[@]}" tests "$@"
