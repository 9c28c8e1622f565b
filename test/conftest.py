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
