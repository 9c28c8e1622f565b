"""What every benchmark section shares: timing helpers, the machine, the policy measured."""
from __future__ import annotations

import os
import platform
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

FEATURES = np.array([0.45, 0.1, 0.35])  # a reach goal in front of the robot
SEEDS = range(30000, 30003)  # no training or evaluation run uses these


def ms(samples: list[float] | np.ndarray) -> dict[str, float]:
    a = np.asarray(samples, dtype=np.float64) * 1e3
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max()), "n": int(a.size)}


def timed(fn: Callable[[], Any], repeats: int, warmup: int = 20) -> list[float]:
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        out.append(time.perf_counter() - start)
    return out


def machine() -> dict[str, Any]:
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import mujoco
    return {"cpu": model, "cores": os.cpu_count(), "python": platform.python_version(),
            "torch": torch.__version__, "numpy": np.__version__, "mujoco": mujoco.__version__,
            "torch_threads": torch.get_num_threads(), "system": platform.platform()}


def shipped():
    """The privileged-state reach policy: the state path, comparable across rounds."""
    from sfp_ros.checkpoints import PRIVILEGED_CHECKPOINT
    from sfp_ros.policy.io import load_policy
    return load_policy(PRIVILEGED_CHECKPOINT)


def shipped_camera():
    """The camera checkpoint policy_node runs by default."""
    from sfp_ros.checkpoints import SHIPPED_CHECKPOINT
    from sfp_ros.policy.io import load_policy
    return load_policy(SHIPPED_CHECKPOINT)


def busy(seconds: float) -> None:
    """Busy-wait (the CPU stays on this thread; caches age as they would between ticks)."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def jsonable(value):
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value
