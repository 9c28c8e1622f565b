"""The simulated FR3 tasks (sim_bridge) as a TaskEnv: the inputs policy_node gets from its
topics, the FR3 observation rule and policy_node's default safety limits."""
from __future__ import annotations

import numpy as np

from sfp_ros.robot.camera import CameraInput
from sfp_ros.robot.fr3 import ARM_DOF, FR3ObservationRule, default_limits
from sfp_ros.robot.observation_rule import image_inputs
from sfp_ros.tasks.task_env import CameraSetup, Reading, StepResult
from sim_bridge.sim.controllers import JTC_FROM_DESIRED
from sim_bridge.sim.env import EnvConfig, FR3Env, Observation
from sim_bridge.sim.realsense import CameraConfig


class FR3TaskEnv:
    """Actions are setpoints (the arm's joints + gripper), filtered by the controller beforehand.

    Args:
        control_hz: control ticks per second (a multiple of the demo rate runs sub-steps).
        features_dim: task features in the observation (None: camera / joints only).
        camera: the policy's camera input (CameraSetup): each frame of each camera reaches
            the controller at its publication time (the D435 timing model), stamped at its
            exposure, through the pipeline policy_node applies to its topics (CameraInput,
            one per camera).
        interpolate_from_desired_state: the JTC's parameter (sim_bridge.core.rules).
    """

    def __init__(self, task: str, control_hz: float, features_dim: int | None,
                 camera: CameraSetup,
                 interpolate_from_desired_state: bool = JTC_FROM_DESIRED) -> None:
        image_shape = camera.image
        self.image_shape = tuple(image_shape) if image_shape else None
        self.depth = camera.depth and image_shape is not None
        size = tuple(camera.frame or image_shape) if image_shape else (
            (camera.video_size, camera.video_size) if camera.video_size else None)
        render = CameraConfig(width=size[1], height=size[0], depth=self.depth,
                              lens=camera.lens) if size else None
        self.cameras = camera.cameras if image_shape else ("camera",)
        self.env = FR3Env(EnvConfig(task=task, control_hz=control_hz, camera=render,
                                    cameras=self.cameras, camera_timing=camera.timing,
                                    interpolate_from_desired_state=interpolate_from_desired_state))
        self.control_hz = control_hz
        self.max_steps = int(self.env.task.timeout_s * control_hz)
        self.use_image = image_shape is not None
        self.features_dim = features_dim
        self.observation_rule = FR3ObservationRule(features_dim, image_shape,
                                                   4 if self.depth else 3,
                                                   cameras=self.cameras)
        self.limits = default_limits()
        self.latency = self.env.config.camera_timing.latency
        self.trained_k = camera.trained_k or (None,) * len(self.cameras)
        self._inputs: dict[str, CameraInput] = {}

    def _result(self, observation: Observation) -> StepResult:
        q = observation.joint_positions
        inputs = {"joint_states": np.concatenate([q[:ARM_DOF], q[ARM_DOF:ARM_DOF + 1]])}
        if self.features_dim:
            inputs["features"] = observation.features
        readings, video = [], None
        for exposure, views in observation.frames:
            if not self.use_image:  # filming only
                video = views[self.cameras[0]].color
                continue
            stamp_ns, arrival = int(round(exposure * 1e9)), exposure + self.latency
            for name, input_name in zip(self.cameras, image_inputs(self.cameras)):
                frame, camera = views[name], self._inputs[name]
                image = camera.add("color", stamp_ns, frame.color)  # as the bridge
                if self.depth:                                      # publishes them
                    image = camera.add("depth", stamp_ns, frame.depth_mm)
                readings.append(Reading(input_name, image, exposure, arrival))
                if name == self.cameras[0]:
                    video = image[:, :, :3]
        return StepResult(inputs=inputs, time=observation.time, success=observation.success,
                          frame=video, readings=readings)

    def reset(self, seed: int) -> StepResult:
        if self.use_image:
            configs = self.env.config.camera_configs()
            self._inputs = {name: CameraInput(self.image_shape, self.depth, k)
                            for name, k in zip(self.cameras, self.trained_k)}
            for name, k in zip(self.cameras, self.trained_k):
                if k is not None:  # the rendered camera's camera_info
                    camera = configs[name]
                    self._inputs[name].set_camera(camera.intrinsics(), camera.height,
                                                  camera.width)
        return self._result(self.env.reset(seed))

    def step(self, action: np.ndarray) -> StepResult:
        return self._result(self.env.step(action))

    def info(self) -> dict[str, object]:
        return self.env.task.info()

    def close(self) -> None:
        self.env.close()
