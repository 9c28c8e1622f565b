"""Test-wide settings: seeded torch, localhost-only DDS with a per-run random domain id."""
import os
import random

import pytest
import torch

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))
os.environ.setdefault("MUJOCO_GL", "egl")
# one thread: these networks are small, and two OpenMP threads on a 2-core machine that is
# busy with anything else (a sim, a render) slow training down by an order of magnitude
torch.set_num_threads(1)


@pytest.fixture(autouse=True)
def _seed() -> None:
    torch.manual_seed(0)
    random.seed(0)


RELIABILITY: list[dict] = []


@pytest.fixture(scope="session")
def reliability():
    """Fault-matrix rows (group, case, expected, observed, counts); written at the end of the
    session to out/reliability.json and out/reliability.md (copied to docs/reliability.md)."""
    yield RELIABILITY
    if not RELIABILITY:
        return
    import json
    from pathlib import Path
    out = Path(__file__).resolve().parent.parent / "out"
    out.mkdir(exist_ok=True)
    (out / "reliability.json").write_text(json.dumps(RELIABILITY, indent=1))
    lines = ["| group | case | expected | observed | counts |", "|---|---|---|---|---|"]
    for row in RELIABILITY:
        counts = ", ".join(f"{k} {v}" for k, v in row["counts"].items())
        lines.append(f"| {row['group']} | {row['case']} | {row['expected']} | "
                     f"{row['observed']} | {counts} |")
    (out / "reliability.md").write_text("\n".join(lines) + "\n")
