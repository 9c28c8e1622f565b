"""The simulated FR3 tasks (sim_bridge) as a TaskEnv: the inputs policy_node gets from its
topics, the FR3 observation rule and policy_node's default safety limits."""
from __future__ import annotations

import numpy as np

from sfp_ros.robot.camera import fit_image, fit_rgbd
from sfp_ros.robot.fr3 import FR3ObservationRule, default_limits
from sfp_ros.tasks.base import StepResult
from sim_bridge.camera import CameraConfig, CameraFrame
from sim_bridge.env import EnvConfig, FR3Env, Observation


class FR3TaskEnv:
    """Actions are setpoints (7 joints + gripper), filtered by the controller beforehand.

    Args:
        control_hz: control ticks per second (a multiple of the demo rate runs sub-steps).
        camera_hz: colour frames per second (the demo rate the policy was trained at).
        features_dim: task features in the observation (None: camera / joints only).
        camera_frame: (h, w) the camera renders, fitted to image_shape by the pipeline
            policy_node applies (default: image_shape itself).
        depth: the image input has the aligned depth as a fourth channel.
    """

    def __init__(self, task: str, control_hz: float, image_shape: tuple[int, int] | None,
                 features_dim: int | None, video_size: int = 0,
                 camera_hz: float | None = None,
                 camera_frame: tuple[int, int] | None = None, depth: bool = False) -> None:
        self.image_shape = tuple(image_shape) if image_shape else None
        self.depth = depth and image_shape is not None
        size = tuple(camera_frame or image_shape) if image_shape else (
            (video_size, video_size) if video_size else None)
        camera = CameraConfig(width=size[1], height=size[0], depth=self.depth) \
            if size else None
        self.env = FR3Env(EnvConfig(task=task, control_hz=control_hz, camera=camera,
                                    camera_hz=camera_hz or control_hz))
        self.control_hz = control_hz
        self.max_steps = int(self.env.task.timeout_s * control_hz)
        self.use_image = image_shape is not None
        self.features_dim = features_dim
        self.observation_rule = FR3ObservationRule(features_dim, image_shape,
                                                   4 if self.depth else 3)
        self.limits = default_limits()
        self._image: np.ndarray | None = None

    def _result(self, observation: Observation) -> StepResult:
        q = observation.joint_positions
        inputs = {"joint_states": np.concatenate([q[:7], q[7:8]])}
        if self.features_dim:
            inputs["features"] = observation.features
        frame = observation.frame
        if frame is not None:  # the newest frame stays until the next, as a camera topic's
            self._image = self._fit(frame)
        if self.use_image:
            inputs["image"] = self._image
        return StepResult(inputs=inputs, time=observation.time, success=observation.success,
                          frame=None if frame is None else self._image[:, :, :3])

    def _fit(self, frame: CameraFrame) -> np.ndarray:
        """A rendered frame -> the policy's image input (policy_node's pipeline)."""
        if self.image_shape is None:  # filming only
            return frame.color
        if self.depth:
            return fit_rgbd(frame.color, frame.depth_mm, self.image_shape)
        return fit_image(frame.color, self.image_shape)

    def reset(self, seed: int) -> StepResult:
        self._image = None
        return self._result(self.env.reset(seed))

    def step(self, action: np.ndarray) -> StepResult:
        return self._result(self.env.step(action))

    def info(self) -> dict[str, object]:
        return self.env.task.info()

    def close(self) -> None:
        self.env.close()
