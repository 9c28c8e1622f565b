"""Training windows from recorded episodes: observation history + T_pred future targets.

Per control step i the observation is [arm joints (7), gripper opening (1), task features (F)]
and, optionally, the colour image. The target trajectory xi has T_pred + 1 knots:
  target="state":  knot j = [measured arm joints at step i + j, gripper command at i + j - 1]
  target="action": knot j = commanded setpoint at step i + j - 1
so knot 0 is where a chunk starts on the robot (measured state, or last command). The gripper
is always its command: closed on a cube, the fingers stop at the cube's width, and imitating
that measurement would let go of the cube. Indices past the episode end repeat the last value
and observations before its start repeat the first, as Diffusion Policy pads.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from sfp_ros.recording.episode import Episode
from sim_bridge.fr3_spec import ARM_JOINTS, FINGER_JOINTS, FINGER_MAX

TARGETS = ("state", "action")


@dataclass(frozen=True)
class DatasetConfig:
    """Attributes:
        obs_horizon: observations per window (the paper uses 2).
        t_pred: prediction horizon in control steps (16).
        target: "state" or "action" imitation.
        image: use the colour image as an observation.
        features: use the task feature vector as an observation.
    """

    obs_horizon: int = 2
    t_pred: int = 16
    target: str = "state"
    image: bool = False
    features: bool = True

    def __post_init__(self) -> None:
        if self.obs_horizon < 1 or self.t_pred < 1:
            raise ValueError("obs_horizon and t_pred must be >= 1")
        if self.target not in TARGETS:
            raise ValueError(f"target must be one of {TARGETS}, got {self.target!r}")


@dataclass
class Batch:
    """Attributes:
        obs_state: (B, H, S) raw low-dimensional observations.
        trajectory: (B, T_pred + 1, D) raw target knots (D = 7 joints + gripper).
        image: (B, H, 3, h, w) uint8 colour images, or None.
    """

    obs_state: Tensor
    trajectory: Tensor
    image: Tensor | None = None

    def to(self, device: torch.device | str) -> "Batch":
        image = None if self.image is None else self.image.to(device)
        return Batch(self.obs_state.to(device), self.trajectory.to(device), image)


def observation_vector(arm: np.ndarray, finger: float, features: np.ndarray | None) -> np.ndarray:
    """One low-dimensional observation: the layout the nodes must reproduce exactly."""
    gripper = np.clip(finger / FINGER_MAX, 0.0, 1.0)
    parts = [np.asarray(arm, np.float64), [gripper]]
    if features is not None:
        parts.append(np.asarray(features, np.float64))
    return np.concatenate(parts)


def _episode_arrays(episode: Episode, config: DatasetConfig) -> tuple[np.ndarray, ...]:
    names = list(episode.joint_names)
    missing = [n for n in ARM_JOINTS + FINGER_JOINTS[:1] if n not in names]
    if missing:
        raise ValueError(f"{episode.path}: joint states lack {missing}")
    steps = len(episode.setpoints)
    if len(episode.joint_positions) < steps or len(episode.features) < steps:
        raise ValueError(f"{episode.path}: fewer joint states/features than setpoints")
    arm = episode.joint_positions[:steps, [names.index(n) for n in ARM_JOINTS]]
    finger = episode.joint_positions[:steps, names.index(FINGER_JOINTS[0])]
    features = episode.features[:steps] if config.features else None
    obs = np.stack([observation_vector(arm[i], finger[i],
                                       None if features is None else features[i])
                    for i in range(steps)])
    start = np.concatenate([arm[0], [np.clip(finger[0] / FINGER_MAX, 0.0, 1.0)]])
    previous_command = np.vstack([start, episode.setpoints[:-1]])  # command before step i
    if config.target == "state":
        targets = np.column_stack([arm, previous_command[:, 7]])
    else:
        targets = previous_command
    if not (np.isfinite(obs).all() and np.isfinite(targets).all()):
        raise ValueError(f"{episode.path}: non-finite values in the episode")
    return obs, targets


class WindowDataset:
    """All windows of a list of episodes, held as tensors (the datasets here are small)."""

    def __init__(self, episodes: list[Episode], config: DatasetConfig) -> None:
        if not episodes:
            raise ValueError("no episodes given")
        self.config = config
        obs_windows, traj_windows, image_windows = [], [], []
        for episode in episodes:
            obs, targets = _episode_arrays(episode, config)
            steps = len(obs)
            idx = np.arange(steps)
            obs_idx = np.clip(idx[:, None] + np.arange(1 - config.obs_horizon, 1), 0, steps - 1)
            tgt_idx = np.clip(idx[:, None] + np.arange(config.t_pred + 1), 0, steps - 1)
            obs_windows.append(obs[obs_idx])
            traj_windows.append(targets[tgt_idx])
            if config.image:
                if episode.color is None or len(episode.color) < steps:
                    raise ValueError(f"{episode.path}: needs one colour image per step")
                image_windows.append(episode.color[:steps][obs_idx])
        self.obs_state = torch.as_tensor(np.concatenate(obs_windows), dtype=torch.float32)
        self.trajectory = torch.as_tensor(np.concatenate(traj_windows), dtype=torch.float32)
        self.image = None
        if config.image:
            images = np.concatenate(image_windows)  # (N, H, h, w, 3)
            self.image = torch.as_tensor(images).permute(0, 1, 4, 2, 3).contiguous()

    def __len__(self) -> int:
        return self.obs_state.shape[0]

    @property
    def obs_dim(self) -> int:
        return self.obs_state.shape[-1]

    @property
    def action_dim(self) -> int:
        return self.trajectory.shape[-1]

    @property
    def image_shape(self) -> tuple[int, int, int] | None:
        return None if self.image is None else tuple(self.image.shape[2:])

    def batch(self, index: Tensor) -> Batch:
        image = None if self.image is None else self.image[index]
        return Batch(self.obs_state[index], self.trajectory[index], image)
