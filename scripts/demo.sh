#!/usr/bin/env bash
# The main job: set up, then run the simulated FR3 (sim_bridge) and the streaming flow policy
# (policy_node, shipped checkpoint) as separate ROS 2 processes for one reach episode.
# Extra arguments go to sim_demo, e.g. `bash scripts/demo.sh --episodes 10`.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
"$ROOT/install/sfp_ros/lib/sfp_ros/sim_demo" --logs out/sim_demo_logs "$@"
