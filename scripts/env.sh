# Sourced by scripts/demo.sh and scripts/test.sh: all set-up in one place.
# - creates (or reuses) the virtual environment .venv and installs requirements.txt into it,
#   skipping the install when requirements.txt has not changed since the last one;
# - builds the ament_python package with colcon into install/ and sources install/setup.sh;
# - limits DDS discovery to this machine and picks a ROS_DOMAIN_ID per run that no
#   other run is using.
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=${SFP_VENV:-$ROOT/.venv}
PYTHON=${PYTHON:-python3}

if [ ! -x "$VENV/bin/python" ]; then
  echo "[sfp_ros] creating virtual environment $VENV"
  "$PYTHON" -m venv "$VENV"
fi
touch "$VENV/COLCON_IGNORE"  # keep colcon from crawling site-packages
# shellcheck disable=SC1091
. "$VENV/bin/activate"

stamp="$VENV/.sfp_requirements.sha256"
want=$(sha256sum "$ROOT/requirements.txt" | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "[sfp_ros] installing pinned dependencies (first run takes a few minutes)"
  python -m pip install -q --upgrade pip
  python -m pip install -q -r "$ROOT/requirements.txt"
  echo "$want" > "$stamp"
fi

echo "[sfp_ros] colcon build"
mkdir -p "$ROOT/log"
if ! (cd "$ROOT" && colcon build --base-paths "$ROOT" >"$ROOT/log/colcon_build.txt" 2>&1); then
  cat "$ROOT/log/colcon_build.txt"
  exit 1
fi
set +u
# shellcheck disable=SC1091
. "$ROOT/install/setup.sh"
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$ROOT/install/sfp_ros:"*) ;;
  *) export AMENT_PREFIX_PATH="$ROOT/install/sfp_ros${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac

# DDS must never leave this machine; a domain of its own keeps parallel runs apart.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# a domain no other run uses now (sfp_ros/ros/domain.py listens ~1 s), random if that fails
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  ROS_DOMAIN_ID=$(python -m sfp_ros.ros.domain) || ROS_DOMAIN_ID=$(( RANDOM % 100 + 1 ))
fi
export ROS_DOMAIN_ID
export MUJOCO_GL=${MUJOCO_GL:-egl}
export PYTHONUNBUFFERED=1
