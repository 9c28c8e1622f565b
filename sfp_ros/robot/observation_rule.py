"""How a robot's named inputs become the policy's observation: the interface every robot
implements (sfp_ros.robot.fr3.FR3ObservationRule, Push-T's in sfp_ros.tasks.pusht) and the
streaming controller consumes."""
from __future__ import annotations

from typing import Protocol

import numpy as np


class ObservationRule(Protocol):
    """names: the inputs; tracked_dims: leading action dimensions compared with the last
    command (the arm's; a gripper stops on objects); check: '' or why a reading is refused;
    compose: (observation, action-space state, measured setpoint) from the newest inputs and
    the last command."""

    names: tuple[str, ...]
    tracked_dims: int

    def check(self, name: str, value: np.ndarray, previous: np.ndarray | None,
              dt: float) -> str: ...

    def compose(self, values: dict[str, np.ndarray], command: np.ndarray | None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
