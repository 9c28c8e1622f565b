#!/usr/bin/env bash
# TEST ONLY: build the franka_msgs-compatible interface package (test/franka_msgs_compat) into
# a throw-away colcon workspace, so the gripper adapter and the bridge's gripper action
# servers can be tested over DDS here. Usage: build_franka_msgs_compat.sh <workspace dir>.
# Prints the install prefix. Never use it on a robot PC: the real franka_msgs lives there.
set -euo pipefail
ws=$1
src=$(cd "$(dirname "${BASH_SOURCE[0]}")/../test/franka_msgs_compat" && pwd)
: "${VIRTUAL_ENV:?activate the virtual environment .venv first}"
mkdir -p "$ws/src"
rm -rf "$ws/src/franka_msgs"
cp -r "$src" "$ws/src/franka_msgs"
rm -f "$ws/src/franka_msgs/COLCON_IGNORE"
# the rosidl wheels' cmake exports name the wheel builder's Python include dirs; point them at
# this interpreter's (idempotent)
include=$(python -c "import sysconfig; print(sysconfig.get_paths()['include'])")
numpy_include=$(python -c "import numpy; print(numpy.get_include())")
find "$VIRTUAL_ENV/share" -name '*__rosidl_generator_pyExport.cmake' -print0 | xargs -0 sed -i \
  -e "s#/opt/python/cp3[0-9]*-cp3[0-9]*/include/python3\.[0-9]*#$include#g" \
  -e "s#/opt/python/cp3[0-9]*-cp3[0-9]*/lib/python3\.[0-9]*/site-packages/numpy/_core/include#$numpy_include#g"
cd "$ws"
if ! CMAKE_PREFIX_PATH=$VIRTUAL_ENV AMENT_PREFIX_PATH=$VIRTUAL_ENV \
    colcon build --base-paths src > build.log 2>&1; then
  cat build.log >&2
  exit 1
fi
echo "$ws/install/franka_msgs"
