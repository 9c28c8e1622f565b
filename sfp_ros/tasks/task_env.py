"""The interface between closed-loop rollouts and a simulator."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from sfp_ros.core.safety import SafetyLimits
from sfp_ros.robot.observation_rule import ObservationRule


@dataclass(frozen=True)
class Reading:
    """One message of a timed stream: input name, value, header stamp and arrival (s)."""

    name: str
    value: np.ndarray
    stamp: float
    arrival: float


@dataclass
class StepResult:
    """Attributes:
        inputs: the newest readings by input name, as the env's observation rule takes them
            (for the FR3 the same inputs policy_node gets from its topics), stamped ``time``.
        time: simulated seconds (those readings' stamp and the controller's clock).
        success: the task's success test now.
        frame: (H, W, 3) uint8 frame for videos, or None.
        readings: messages of streams with their own timing (the camera's), in order of
            arrival since the previous step, each with its stamp and arrival time.
    """

    inputs: dict[str, np.ndarray]
    time: float
    success: bool
    frame: np.ndarray | None = None
    readings: list[Reading] = field(default_factory=list)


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
