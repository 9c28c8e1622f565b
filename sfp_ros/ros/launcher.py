"""Start the installed executables as `ros2 run sfp_ros <exe>` would (ros2cli is not here).

ros2run looks the package prefix up in the ament index and runs <prefix>/lib/<pkg>/<exe>;
this does the same, so tests and the demo exercise exactly what a user runs.
"""
from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path
from typing import Any

from ament_index_python.packages import (PackageNotFoundError, get_package_prefix,
                                         get_package_share_directory)

PACKAGE = "sfp_ros"


def executable(name: str, package: str = PACKAGE) -> Path:
    try:
        prefix = Path(get_package_prefix(package))
    except (PackageNotFoundError, OSError) as error:  # OSError: AMENT_PREFIX_PATH unset
        raise FileNotFoundError(
            f"package {package!r} is not in the ament index (AMENT_PREFIX_PATH="
            f"{os.environ.get('AMENT_PREFIX_PATH', '')!r}); run colcon build and source "
            "install/setup.sh") from error
    path = prefix / "lib" / package / name
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f"{path} is not an installed executable of {package}")
    return path


def config_file(name: str, package: str = PACKAGE) -> Path:
    """An installed parameter file, e.g. config_file("sim.yaml")."""
    executable("policy_node", package)  # same clear error when the package is not built
    path = Path(get_package_share_directory(package)) / "config" / name
    if not path.is_file():
        raise FileNotFoundError(f"{path} is not installed; rebuild with colcon build")
    return path


def _ros_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_ros_value(v) for v in value) + "]"
    return str(value)


def start(name: str, params_file: Path | None = None, params: dict[str, Any] | None = None,
          log: Path | None = None) -> subprocess.Popen:
    """Run an installed executable with --ros-args (params file first, then overrides)."""
    args = [str(executable(name)), "--ros-args"]
    if params_file is not None:
        args += ["--params-file", str(params_file)]
    for key, value in (params or {}).items():
        args += ["-p", f"{key}:={_ros_value(value)}"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    out = open(log, "w") if log else subprocess.DEVNULL
    return subprocess.Popen(args, env=env, stdout=out, stderr=subprocess.STDOUT)


def stop(process: subprocess.Popen, timeout: float = 10.0) -> int:
    """SIGINT (Ctrl-C) and wait; returns the exit code (kills only if it hangs)."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode
