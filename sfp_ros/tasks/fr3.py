"""The simulated FR3 tasks (sim_bridge) as a TaskEnv, with policy_node's safety filter."""
from __future__ import annotations

import numpy as np

from sfp_ros.core.safety import SafetyFilter, SafetyLimits
from sfp_ros.policy.dataset import observation_vector
from sfp_ros.tasks.base import StepResult
from sim_bridge.camera import CameraConfig
from sim_bridge.env import EnvConfig, FR3Env, Observation
from sim_bridge.fr3_spec import DDQ_MAX, DQ_MAX, Q_MAX, Q_MIN


def default_limits() -> SafetyLimits:
    """policy_node's defaults (config/sim.yaml)."""
    return SafetyLimits(q_min=Q_MIN, q_max=Q_MAX, dq_max=DQ_MAX, ddq_max=DDQ_MAX)


class FR3TaskEnv:
    """Actions are setpoints (7 joints + gripper); each passes the safety filter first."""

    def __init__(self, task: str, control_hz: float, image_shape: tuple[int, int] | None,
                 use_features: bool, video_size: int = 0) -> None:
        size = tuple(image_shape) if image_shape else (
            (video_size, video_size) if video_size else None)
        camera = CameraConfig(width=size[1], height=size[0], depth=False) if size else None
        self.env = FR3Env(EnvConfig(task=task, control_hz=control_hz, camera=camera,
                                    camera_hz=control_hz))
        self.control_hz = control_hz
        self.max_steps = int(self.env.task.timeout_s * control_hz)
        self.use_image = image_shape is not None
        self.use_features = use_features
        self.safety = SafetyFilter(default_limits(), 1.0 / control_hz)
        self._command = np.zeros(8)
        self.clipped = 0

    def _result(self, observation: Observation) -> StepResult:
        q = observation.joint_positions
        features = observation.features if self.use_features else None
        color = None if observation.frame is None else observation.frame.color
        # gripper "state" is the last command: closed on a cube the fingers stop at its width
        return StepResult(obs_state=observation_vector(q[:7], q[7], features),
                          state=np.concatenate([q[:7], self._command[7:]]),
                          command=self._command.copy(),
                          success=observation.success,
                          image=color if self.use_image else None, frame=color)

    def reset(self, seed: int) -> StepResult:
        observation = self.env.reset(seed)
        self._command = np.concatenate([observation.joint_positions[:7], [observation.gripper]])
        self.safety.reset(self._command)
        self.clipped = 0
        return self._result(observation)

    def step(self, action: np.ndarray) -> StepResult:
        result = self.safety(action)
        self.clipped += bool(result.clipped)
        self._command = result.setpoint
        return self._result(self.env.step(self._command))

    def info(self) -> dict[str, object]:
        return {**self.env.task.info(), "clipped": self.clipped}

    def close(self) -> None:
        self.env.close()
