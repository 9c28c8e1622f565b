"""Entry points of the nodes: a missing Python dependency is named, not a traceback.

On a robot PC with a system ROS 2 Jazzy, torch, diffusers, safetensors and mcap come from
requirements-robot.txt (pip, in a venv with --system-site-packages); a node started without
them says which package is missing and how to install it.
"""
from __future__ import annotations

import importlib
import os
import sys

INSTALL_HINT = ("install the Python dependencies: pip install -r requirements-robot.txt "
                "(robot PC, see README 'Install on the robot PC') or -r requirements.txt")


def _run(module: str, executable: str) -> int:
    try:
        main = importlib.import_module(module).main
    except ModuleNotFoundError as error:
        print(f"[{executable}] missing Python package {error.name!r}: {INSTALL_HINT}",
              file=sys.stderr)
        return 2
    return main()


def policy_node() -> int:
    # one BLAS thread (set before numpy loads): the node is one control thread, and
    # OpenBLAS' worker threads spin against it (a 320x240 frame's resize took 32 ms with
    # them on a busy 2-core machine, 1.3 ms without); torch gets num_threads separately
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    return _run("sfp_ros.nodes.policy_node", "policy_node")


def recorder() -> int:
    return _run("sfp_ros.nodes.recorder", "recorder")


def teleop() -> int:
    return _run("sfp_ros.nodes.teleop", "teleop")


def sim_bridge() -> int:
    return _run("sim_bridge.node", "sim_bridge")
