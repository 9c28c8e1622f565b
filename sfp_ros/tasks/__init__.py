"""Task plug-ins for evaluation: each adapts one simulator to the TaskEnv interface.

A method never knows which task it runs: rollouts only see observation vectors, images,
the measured action-space state and success. Adding a benchmark = one adapter + its data.
"""
from __future__ import annotations

from sfp_ros.tasks.base import StepResult, TaskEnv

FR3_TASKS = ("reach", "pick_lift", "bimodal")


def make_task_env(name: str, control_hz: float, image_shape: tuple[int, int] | None = None,
                  use_features: bool = True, video_size: int = 0) -> TaskEnv:
    """The env for ``name``: an FR3 task of sim_bridge, or "pusht" (needs gym-pusht)."""
    if name in FR3_TASKS:
        from sfp_ros.tasks.fr3 import FR3TaskEnv
        return FR3TaskEnv(name, control_hz, image_shape, use_features, video_size)
    if name == "pusht":
        from sfp_ros.tasks.pusht import PushTTaskEnv
        return PushTTaskEnv(image=image_shape is not None, video=video_size > 0)
    raise ValueError(f"unknown task {name!r}; choose one of {FR3_TASKS + ('pusht',)}")


__all__ = ["StepResult", "TaskEnv", "make_task_env"]
