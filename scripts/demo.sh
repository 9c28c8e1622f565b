#!/usr/bin/env bash
# The sfp_ros demo: set everything up, then run the demo and write its outputs under out/.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
python -m sfp_ros.toy.demo --out out/toy_demo.png "$@"
