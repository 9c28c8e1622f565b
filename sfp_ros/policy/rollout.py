"""Closed-loop episodes of a policy in the sim env, executed as on the robot.

Each control tick takes the newest observation, asks the policy for one setpoint (SFP: one
Euler step; chunk methods: a whole chunk at chunk boundaries, then one stored action per
tick), passes it through the same safety filter as policy_node and steps the env. The
runner never knows the task: it only sees observations, setpoints and ``task.info()``.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import torch

from sfp_ros.core.safety import SafetyFilter, SafetyLimits
from sfp_ros.policy.base import Policy
from sfp_ros.policy.dataset import observation_vector
from sim_bridge.env import FR3Env, Observation
from sim_bridge.fr3_spec import DDQ_MAX, DQ_MAX, Q_MAX, Q_MIN


def default_limits() -> SafetyLimits:
    return SafetyLimits(q_min=Q_MIN, q_max=Q_MAX, dq_max=DQ_MAX, ddq_max=DDQ_MAX)


@dataclass
class EpisodeResult:
    """Attributes:
        seed, success, steps: episode outcome.
        first_action_s: observation -> first setpoint (encode + first action) in seconds.
        action_s: compute time per setpoint (chunk methods pay whole chunks at boundaries).
        clipped: setpoints the safety filter had to change.
        info: the task's own facts (e.g. collided, side).
        frames: colour frames when recording video.
    """

    seed: int
    success: bool
    steps: int
    first_action_s: float
    action_s: list[float]
    clipped: int
    info: dict[str, object]
    frames: list[np.ndarray] = field(default_factory=list, repr=False)


class ObservationHistory:
    """The last H observations as the policy's input tensors (padded with the first)."""

    def __init__(self, horizon: int, use_features: bool, use_image: bool) -> None:
        self.horizon = horizon
        self.use_features = use_features
        self.use_image = use_image
        self._states: deque[np.ndarray] = deque(maxlen=horizon)
        self._images: deque[np.ndarray] = deque(maxlen=horizon)

    def push(self, state: np.ndarray, image: np.ndarray | None) -> None:
        if self.use_image and image is None:
            raise ValueError("policy needs a colour image every control step")
        while len(self._states) < self.horizon - 1:  # first push pads the history
            self._states.append(state)
            if self.use_image:
                self._images.append(image)
        self._states.append(state)
        if self.use_image:
            self._images.append(image)

    def tensors(self, device: torch.device) -> tuple[torch.Tensor, torch.Tensor | None]:
        state = torch.as_tensor(np.stack(self._states), dtype=torch.float32, device=device)
        image = None
        if self.use_image:
            image = torch.as_tensor(np.stack(self._images), device=device).permute(0, 3, 1, 2)
            image = image.unsqueeze(0)
        return state.unsqueeze(0), image


def _state(observation: Observation, use_features: bool) -> np.ndarray:
    features = observation.features if use_features else None
    return observation_vector(observation.joint_positions[:7], observation.joint_positions[7],
                              features)


def run_policy_episode(env: FR3Env, policy: Policy, metadata: dict, seed: int,
                       record_video: bool = False) -> EpisodeResult:
    """One seeded episode; success as soon as the task reports it (or at the timeout)."""
    dataset = metadata["dataset"]
    history = ObservationHistory(dataset["obs_horizon"], dataset["features"], dataset["image"])
    observation = env.reset(seed)
    policy.reset(seed)
    device = policy.device
    safety = SafetyFilter(default_limits(), 1.0 / env.config.control_hz)
    last_command = np.concatenate([observation.joint_positions[:7], [observation.gripper]])
    safety.reset(last_command)
    steps = int(env.task.timeout_s * env.config.control_hz)
    action_s, clipped, frames, first = [], 0, [], None
    for step in range(steps):
        frame = observation.frame
        if record_video and frame is not None:
            frames.append(frame.color)
        history.push(_state(observation, dataset["features"]),
                     None if frame is None else frame.color)
        tick = time.perf_counter()
        if policy.chunk_done:
            if dataset["target"] == "state":
                start = np.concatenate([observation.joint_positions[:7], last_command[7:]])
            else:
                start = last_command
            obs_state, image = history.tensors(device)
            start_t = torch.as_tensor(start, dtype=torch.float32, device=device).unsqueeze(0)
            policy.begin_chunk(obs_state, image, start_t)
        action = policy.next_action()[0].double().cpu().numpy()
        action_s.append(time.perf_counter() - tick)
        first = action_s[0] if first is None else first
        result = safety(action)
        clipped += bool(result.clipped)
        last_command = result.setpoint
        observation = env.step(last_command)
        if observation.success:
            break
    return EpisodeResult(seed=seed, success=observation.success, steps=step + 1,
                         first_action_s=first, action_s=action_s, clipped=clipped,
                         info=env.task.info(), frames=frames)
