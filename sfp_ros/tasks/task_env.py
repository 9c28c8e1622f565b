"""The interface between closed-loop rollouts and a simulator."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from sfp_ros.core.safety import SafetyLimits
from sfp_ros.robot.camera_timing import CameraTiming
from sfp_ros.robot.checkpoint_meta import CheckpointMeta
from sfp_ros.robot.observation_rule import ObservationRule


@dataclass(frozen=True)
class CameraSetup:
    """How an env films for the policy: one value from the checkpoint and the command line.

    image: (h, w) of the network's input (None: the policy sees no camera); frame: (h, w) the
    camera renders, fitted to image as policy_node fits its topic's frames (None: = image);
    depth: the aligned depth is a fourth channel; trained_k: the camera matrix of the input
    (frames are warped from the rendered lens into it; None: centre crop), one per camera;
    cameras: the input's cameras by realsense-ros name, in channel order; lens: (fx, fy,
    cx, cy) px of another unit to render as the external camera (None: nominal); timing:
    the D435 timing model; video_size: the square frame of filmed episodes of a policy
    without a camera (0: none).
    """

    image: tuple[int, int] | None = None
    frame: tuple[int, int] | None = None
    depth: bool = False
    trained_k: tuple[np.ndarray | None, ...] | None = field(default=None, compare=False)
    cameras: tuple[str, ...] = ("camera",)
    lens: tuple[float, float, float, float] | None = None
    timing: CameraTiming = field(default_factory=CameraTiming)
    video_size: int = 0

    @classmethod
    def of(cls, meta: CheckpointMeta, frame: tuple[int, int] | None = None,
           lens: tuple[float, float, float, float] | None = None,
           timing: CameraTiming | None = None, video_size: int = 0) -> "CameraSetup":
        """The camera a checkpoint was trained with (rendered as recorded unless another
        frame / lens is asked for: the same field of view, fitted as on the robot)."""
        image = meta.image_size
        return cls(image=image, frame=frame or meta.camera_frame, depth=meta.image_channels == 4,
                   trained_k=tuple(c.k for c in meta.cameras) if image else None,
                   cameras=meta.camera_names if image else ("camera",), lens=lens,
                   timing=timing or CameraTiming(), video_size=0 if image else video_size)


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
