"""The interface between closed-loop rollouts and a simulator."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sfp_ros.control.streaming import ObservationRule
from sfp_ros.core.safety import SafetyLimits


@dataclass
class StepResult:
    """Attributes:
        inputs: the newest readings by input name, as the env's observation rule takes them
            (for the FR3 the same inputs policy_node gets from its topics).
        time: simulated seconds (the readings' stamp and the controller's clock).
        success: the task's success test now.
        frame: (H, W, 3) uint8 frame for videos, or None.
    """

    inputs: dict[str, np.ndarray]
    time: float
    success: bool
    frame: np.ndarray | None = None


class TaskEnv(Protocol):
    control_hz: float
    max_steps: int
    observation_rule: ObservationRule
    limits: SafetyLimits | None  # the robot's safety filter limits (None: no joint limits)

    def reset(self, seed: int) -> StepResult: ...

    def step(self, action: np.ndarray) -> StepResult:
        """Apply one (already filtered) action."""

    def info(self) -> dict[str, object]:
        """Facts about the episode so far (collisions, coverage, ...)."""

    def close(self) -> None: ...
