"""Task plug-ins for evaluation: each adapts one simulator to the TaskEnv interface.

A method never knows which task it runs: rollouts only see named inputs, the env's
observation rule and limits, and success. Adding a benchmark = one adapter + its data.
"""
from __future__ import annotations

from sfp_ros.robot import pusher
from sfp_ros.tasks.task_env import CameraSetup, StepResult, TaskEnv

FR3_TASKS = ("reach", "pick_lift", "bimodal")
PUSHT_TASKS = tuple(pusher.TASKS)  # "pusht", "pusht_sfp": one per protocol


def make_task_env(name: str, control_hz: float, features_dim: int | None = None,
                  camera: CameraSetup | None = None,
                  interpolate_from_desired_state: bool | None = None) -> TaskEnv:
    """The env for ``name``: an FR3 task of sim_bridge, or "pusht" / "pusht_sfp" (Push-T on
    Diffusion Policy's protocol or the SFP authors'; needs gym-pusht).
    control_hz above the policy's demo rate runs Euler sub-steps; camera: what the policy's
    camera input is and how the env films it (default: no camera);
    interpolate_from_desired_state: the FR3 JTC's parameter (sim_bridge.core.rules; None:
    the bridge's default)."""
    camera = camera or CameraSetup()
    if name in FR3_TASKS:
        from sfp_ros.tasks.fr3_sim import FR3TaskEnv
        from sim_bridge.sim.controllers import JTC_FROM_DESIRED
        return FR3TaskEnv(name, control_hz, features_dim, camera,
                          JTC_FROM_DESIRED if interpolate_from_desired_state is None
                          else interpolate_from_desired_state)
    if interpolate_from_desired_state is not None:
        raise ValueError(f"{name} has no JTC (interpolate_from_desired_state is the FR3's)")
    if name in PUSHT_TASKS:
        from sfp_ros.tasks.pusht import PushTTaskEnv
        protocol = pusher.TASKS[name]
        return PushTTaskEnv(image=camera.image is not None,
                            layout=pusher.layout_of(features_dim),
                            video=camera.video_size > 0, protocol=protocol)
    raise ValueError(f"unknown task {name!r}; choose one of {FR3_TASKS + PUSHT_TASKS}")


__all__ = ["CameraSetup", "StepResult", "TaskEnv", "make_task_env"]
