"""Task plug-ins for evaluation: each adapts one simulator to the TaskEnv interface.

A method never knows which task it runs: rollouts only see named inputs, the env's
observation rule and limits, and success. Adding a benchmark = one adapter + its data.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from sfp_ros.tasks.task_env import StepResult, TaskEnv

if TYPE_CHECKING:
    from sfp_ros.robot.camera_timing import CameraTiming

FR3_TASKS = ("reach", "pick_lift", "bimodal")


def make_task_env(name: str, control_hz: float, image_shape: tuple[int, int] | None = None,
                  features_dim: int | None = None, video_size: int = 0,
                  camera_timing: CameraTiming | None = None,
                  camera_frame: tuple[int, int] | None = None, depth: bool = False,
                  trained_k=None, lens: tuple[float, float, float, float] | None = None
                  ) -> TaskEnv:
    """The env for ``name``: an FR3 task of sim_bridge, or "pusht" (needs gym-pusht).
    control_hz above the policy's demo rate runs Euler sub-steps; FR3 camera frames come
    with camera_timing (default: the bridge's D435 model); depth adds the aligned depth as
    a fourth image channel; trained_k (the checkpoint's camera_k) warps frames from the
    rendered camera (lens: another unit's fx, fy, cx, cy) into the trained one."""
    if name in FR3_TASKS:
        from sfp_ros.tasks.fr3_sim import FR3TaskEnv
        return FR3TaskEnv(name, control_hz, image_shape, features_dim, video_size,
                          camera_timing, camera_frame, depth, trained_k, lens)
    if name == "pusht":
        from sfp_ros.tasks.pusht import PushTTaskEnv
        return PushTTaskEnv(image=image_shape is not None, keypoints=bool(features_dim),
                            video=video_size > 0)
    raise ValueError(f"unknown task {name!r}; choose one of {FR3_TASKS + ('pusht',)}")


__all__ = ["StepResult", "TaskEnv", "make_task_env"]
