#!/usr/bin/env bash
# The sfp_ros test suite: set everything up, then run pytest (extra arguments go to pytest).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
echo "[sfp_ros] ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"
python -m pytest -q --durations=10 test "$@"
