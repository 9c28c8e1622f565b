"""The interface between closed-loop rollouts and a simulator."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass
class StepResult:
    """Attributes:
        obs_state: (S,) low-dimensional observation in the layout the policy was trained on.
        state: (D,) the measured action-space state a state-imitation chunk starts from.
        command: (D,) the action last applied (after the env's limits); an action-imitation
            chunk starts here. At reset it equals state.
        success: the task's success test now.
        image: (h, w, 3) uint8 policy image, or None.
        frame: (H, W, 3) uint8 frame for videos, or None.
    """

    obs_state: np.ndarray
    state: np.ndarray
    command: np.ndarray
    success: bool
    image: np.ndarray | None = None
    frame: np.ndarray | None = None


class TaskEnv(Protocol):
    control_hz: float
    max_steps: int

    def reset(self, seed: int) -> StepResult: ...

    def step(self, action: np.ndarray) -> StepResult:
        """Apply one action (the adapter enforces the robot's own limits)."""

    def info(self) -> dict[str, object]:
        """Facts about the episode so far (collisions, coverage, clipped actions, ...)."""

    def close(self) -> None: ...
