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


IMAGE = "image"  # the first camera's input; another camera's is "image_<camera name>"


def image_inputs(cameras: tuple[str, ...]) -> tuple[str, ...]:
    """The input names of the cameras' images, in the checkpoint's camera order."""
    return tuple(IMAGE if i == 0 else f"{IMAGE}_{name}" for i, name in enumerate(cameras))


def is_image_input(name: str) -> bool:
    return name == IMAGE or name.startswith(IMAGE + "_")


def joined_image(values: dict[str, np.ndarray], names: tuple[str, ...]) -> np.ndarray | None:
    """The policy's image input: each camera's (h, w, C) side by side on the channel axis
    (None for a policy without a camera)."""
    images = [values[n] for n in names if is_image_input(n) and n in values]
    if not images:
        return None
    return images[0] if len(images) == 1 else np.concatenate(images, axis=2)
