"""Closed-loop episodes of a policy in a task env, executed as on the robot.

Each control tick takes the newest observation, asks the policy for one action (SFP: one
Euler step; chunk methods: a whole chunk at chunk boundaries, then one stored action per
tick) and steps the env, whose adapter applies the robot's own limits (for the FR3, the same
safety filter as policy_node). The runner never knows the task: it only sees a TaskEnv.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import torch

from sfp_ros.policy.base import Policy
from sfp_ros.tasks.base import TaskEnv


@dataclass
class EpisodeResult:
    """Attributes:
        seed, success, steps: episode outcome.
        first_action_s: observation -> first action (encode + first action) in seconds.
        action_s: compute time per action (chunk methods pay whole chunks at boundaries).
        info: the task's own facts (e.g. collided, side, coverage, clipped actions).
        frames: colour frames when recording video.
    """

    seed: int
    success: bool
    steps: int
    first_action_s: float
    action_s: list[float]
    info: dict[str, object]
    frames: list[np.ndarray] = field(default_factory=list, repr=False)


class ObservationHistory:
    """The last H observations as the policy's input tensors (padded with the first)."""

    def __init__(self, horizon: int, use_image: bool) -> None:
        self.horizon = horizon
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


def next_action(policy: Policy, history: ObservationHistory, target: str, state: np.ndarray,
                command: np.ndarray) -> np.ndarray:
    """One action; at a chunk boundary first encode the history and start the chunk from the
    measured state (state imitation) or the last applied command (action imitation)."""
    if policy.chunk_done:
        start = state if target == "state" else command
        obs_state, image = history.tensors(policy.device)
        policy.begin_chunk(obs_state, image, torch.as_tensor(
            start, dtype=torch.float32, device=policy.device).unsqueeze(0))
    return policy.next_action()[0].double().cpu().numpy()


def run_policy_episode(env: TaskEnv, policy: Policy, metadata: dict, seed: int,
                       record_video: bool = False) -> EpisodeResult:
    """One seeded episode; success as soon as the task reports it (or at max_steps)."""
    dataset = metadata["dataset"]
    history = ObservationHistory(dataset["obs_horizon"], dataset["image"])
    result = env.reset(seed)
    policy.reset(seed)
    action_s, frames, first = [], [], None
    for step in range(env.max_steps):
        if record_video and result.frame is not None:
            frames.append(result.frame)
        history.push(result.obs_state, result.image)
        tick = time.perf_counter()
        action = next_action(policy, history, dataset["target"], result.state, result.command)
        action_s.append(time.perf_counter() - tick)
        first = action_s[0] if first is None else first
        result = env.step(action)
        if result.success:
            break
    info = env.info()
    return EpisodeResult(seed=seed, success=result.success, steps=step + 1,
                         first_action_s=first, action_s=action_s, info=info, frames=frames)
