"""Training windows from recorded episodes: observation history + T_pred future targets.

Per control step i the observation is [arm joints, gripper opening (1), task features (F)]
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
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from sfp_ros.core.horizons import OBS_HORIZON, T_PRED
from sfp_ros.recording.arrays import EpisodeArrays
from sfp_ros.recording.episode import STAMP_SLACK, CameraRecording, Episode, newest_index
from sfp_ros.robot.camera import fit_image, fit_rgbd, fitted_intrinsics
from sfp_ros.robot.fr3 import (ARM_DOF, ARM_JOINTS, FINGER_JOINTS, FR3, GRIPPER_SPEED,
                               GRIPPER_WIDTH, measured_setpoint, observation_vector)
from sfp_ros.robot.topics import CAMERA, CameraTopics

TARGETS = ("state", "action")
HAND_RATE = GRIPPER_SPEED / GRIPPER_WIDTH  # 1.25 / s: the fastest the fingers follow a command


AUX_TARGETS = ("", "task_features", "keypoint")


@dataclass(frozen=True)
class DatasetConfig:
    """Attributes:
        obs_horizon: observations per window (the paper uses 2).
        t_pred: prediction horizon in control steps (16).
        target: "state" or "action" imitation.
        image: use the colour image as an observation.
        depth: add the aligned depth image as a fourth channel (needs image).
        features: use the task feature vector as an observation (the simulator's
            /sfp/task_features: a robot recording has none, so off by default).
        demo_hz: control steps per second the recordings are resampled to, for recordings
            without the project's episode metadata (e.g. `ros2 bag record` on the robot).
        image_size: (h, w) network input: recorded frames go through the camera pipeline
            policy_node applies to the live stream (sfp_ros.robot.camera.fit_image: centre
            crop to the aspect, area resize); None keeps the recorded size.
        cameras: the realsense-ros camera names whose frames the image holds, side by side
            in this order (each fitted to image_size; e.g. ("camera", "wrist")).
        aux_target: a training-only target for the image encoder at each observation step
            (Batch.aux), never an input: "task_features" (the simulator's
            /sfp/task_features: a robot has none), "keypoint" (where the demonstration
            went, from its own joint states: the TCP position and yaw by forward kinematics
            where the gripper first closed, else at the episode's end; any recording has
            it) or "" (none).
        gripper_rate: the fastest the gripper command may change in the training data, per
            second (None: as recorded). A button steps it 1 -> 0 in one step, a jump the
            flow's target turns into a spike that outweighs the arm in the loss; the hand
            cannot follow faster than its 0.1 m/s anyway (1.25 / s, the expert's close).
    """

    obs_horizon: int = OBS_HORIZON
    t_pred: int = T_PRED
    target: str = "state"
    image: bool = False
    features: bool = False
    demo_hz: float | None = None
    image_size: tuple[int, int] | None = None
    depth: bool = False
    aux_target: str = ""
    cameras: tuple[str, ...] = (CAMERA,)
    gripper_rate: float | None = HAND_RATE

    def __post_init__(self) -> None:
        object.__setattr__(self, "cameras", tuple(self.cameras))
        if not self.cameras or len(set(self.cameras)) != len(self.cameras):
            raise ValueError(f"cameras must name one or more cameras once each, got "
                             f"{self.cameras}")
        for name in self.cameras:
            CameraTopics(name)  # validates the name
        if self.depth and not self.image:
            raise ValueError("depth is a channel of the image: set image too")
        if self.aux_target not in AUX_TARGETS:
            raise ValueError(f"aux_target must be one of {AUX_TARGETS}, got "
                             f"{self.aux_target!r}")
        if self.aux_target and not self.image:
            raise ValueError("aux_target is a target for the image encoder: set image too")
        if self.obs_horizon < 1 or self.t_pred < 1:
            raise ValueError("obs_horizon and t_pred must be >= 1")
        if self.image_size is not None:
            object.__setattr__(self, "image_size", tuple(int(v) for v in self.image_size))
            if len(self.image_size) != 2 or min(self.image_size) < 8:
                raise ValueError(f"image_size must be (h, w) >= 8, got {self.image_size}")
        if self.target not in TARGETS:
            raise ValueError(f"target must be one of {TARGETS}, got {self.target!r}")
        if self.gripper_rate is not None and not self.gripper_rate > 0:
            raise ValueError(f"gripper_rate must be > 0 (per second) or None, got "
                             f"{self.gripper_rate}")

    @property
    def reads_features(self) -> bool:
        """Whether training reads the simulator's /sfp/task_features (input or target)."""
        return self.features or self.aux_target == "task_features"


@dataclass
class Batch:
    """Attributes:
        obs_state: (B, H, S) raw low-dimensional observations.
        trajectory: (B, T_pred + 1, D) raw target knots (D = the arm's joints + gripper).
        image: (B, H, C, h, w) uint8 images (colour [+ depth]), or None.
        aux: (B, H, F) raw task features at the observation steps (training targets only).
    """

    obs_state: Tensor
    trajectory: Tensor
    image: Tensor | None = None
    aux: Tensor | None = None

    def to(self, device: torch.device | str) -> "Batch":
        image = None if self.image is None else self.image.to(device)
        aux = None if self.aux is None else self.aux.to(device)
        return Batch(self.obs_state.to(device), self.trajectory.to(device), image, aux)


def newest_before(times: np.ndarray, at: np.ndarray, what: str, path: Path) -> np.ndarray:
    """newest_index, refusing streams that are empty, go backwards or start too late."""
    if len(times) == 0:
        raise ValueError(f"{path}: no {what} messages")
    if np.any(np.diff(times) < 0):
        raise ValueError(f"{path}: {what} stamps go backwards")
    index = newest_index(times, at)
    if index[0] < 0:
        raise ValueError(f"{path}: the first setpoint ({at[0]:.3f} s) precedes every {what} "
                         f"message (first at {times[0]:.3f} s)")
    return index


def fr3_episode_arrays(episode: Episode, config: DatasetConfig) -> EpisodeArrays:
    """An FR3 recording as arrays: joints matched by name, every stream resampled by its own
    stamps to the control steps (the newest message at or before each step), over the span
    in which every stream the policy needs is present. A kinesthetic recording (no
    commands: the arm was moved by hand) has as its action at each step where the arm was
    measured one step later, with the gripper command its fingers' motion implies."""
    names = list(episode.joint_names)
    missing = [n for n in ARM_JOINTS + FINGER_JOINTS[:1] if n not in names]
    if missing:
        raise ValueError(f"{episode.path}: joint states lack {missing}")
    demo_hz = float(episode.metadata.get("control_hz") or config.demo_hz or 0)
    if not demo_hz > 0:
        raise ValueError(f"{episode.path}: no control_hz in the recording's metadata; set "
                         "the dataset's demo_hz (the rate to resample it to)")
    cameras = [episode.camera(name) for name in config.cameras] if config.image else []
    arrivals = [c.image_arrival if len(c.image_arrival) else c.image_time for c in cameras]
    for name, arrival in zip(config.cameras, arrivals):
        if not len(arrival):
            raise ValueError(f"{episode.path}: needs colour images of camera {name!r} on "
                             f"{CameraTopics(name).color}")
    at = step_times(episode, demo_hz, arrivals,
                    episode.feature_time if config.reads_features else None)
    joints = newest_before(episode.joint_time, at, "joint state", episode.path)
    arm = episode.joint_positions[joints][:, [names.index(n) for n in ARM_JOINTS]]
    opening = [FR3.gripper_opening(f)
               for f in episode.joint_positions[joints, names.index(FINGER_JOINTS[0])]]
    features = None
    if config.reads_features:
        features = episode.features[newest_before(episode.feature_time, at, "task feature",
                                                  episode.path)]
    obs = np.stack([observation_vector(arm[i], opening[i],
                                       features[i] if config.features else None)
                    for i in range(len(at))])
    if episode.kinesthetic:  # where the hand took the arm next, the command its fingers imply
        gripper = episode.gripper[newest_before(episode.gripper_time, at, "gripper",
                                                episode.path)]
        actions = np.column_stack([np.vstack([arm[1:], arm[-1:]]),
                                   np.r_[gripper[1:], gripper[-1:]]])
    else:
        actions = episode.setpoints[newest_before(episode.setpoint_time, at, "setpoint",
                                                  episode.path)]
    if config.gripper_rate is not None:
        actions = actions.copy()
        actions[:, ARM_DOF] = rate_limited(actions[:, ARM_DOF], config.gripper_rate / demo_hz)
    start = measured_setpoint(arm[0], opening[0])
    previous_command = np.vstack([start, actions[:-1]])  # command before step i
    state = np.column_stack([arm, previous_command[:, ARM_DOF]])
    images, camera = None, {}
    if config.image:
        # the newest frame a policy had at each step: by arrival (published / recorded),
        # as policy_node's newest frame and the evaluation's (sfp_ros.robot.camera_timing)
        fitted, contracts = [], []
        for name, recording, arrival in zip(config.cameras, cameras, arrivals):
            frames = newest_before(arrival, at, f"colour image of {name!r}", episode.path)
            views, size = _fitted_frames(episode, recording, frames, config)
            fitted.append(views)
            height, width = recording.frame_size or views.shape[1:3]
            contract = {"name": name, "frame": [int(height), int(width)], "k": None}
            if recording.camera_k is not None:  # what the network's input sees
                contract["k"] = fitted_intrinsics(recording.camera_k, height, width,
                                                  size).tolist()
            contracts.append(contract)
        images = np.concatenate(fitted, axis=-1)  # the cameras' channels side by side
        camera = {"camera_frame": contracts[0]["frame"], "cameras": contracts}
        if contracts[0]["k"] is not None:
            camera["camera_k"] = contracts[0]["k"]
        if "camera_rate" in episode.metadata:  # the simulated camera's timing model
            camera["camera_timing"] = {"rate": float(episode.metadata["camera_rate"]),
                                       "latency": float(episode.metadata["camera_latency"])}
    return EpisodeArrays(obs=obs, state=state, actions=actions, images=images,
                         metadata={**episode.metadata, "control_hz": demo_hz,
                                   "path": str(episode.path), **camera},
                         features=_aux(config, features, arm, actions))


def rate_limited(values: np.ndarray, step: float) -> np.ndarray:
    """``values`` followed at most ``step`` per sample, from the first one on (causal)."""
    out = np.empty(len(values))
    current = float(values[0]) if len(values) else 0.0
    for i, value in enumerate(values):
        current += float(np.clip(value - current, -step, step))
        out[i] = current
    return out


def _aux(config: DatasetConfig, features: np.ndarray | None, arm: np.ndarray,
         actions: np.ndarray) -> np.ndarray | None:
    """The aux_target at each step (None without one)."""
    if config.aux_target == "task_features":
        return features
    if config.aux_target == "keypoint":
        return np.tile(demo_keypoint(arm, actions[:, ARM_DOF]), (len(arm), 1))
    return None


def demo_keypoint(arm: np.ndarray, gripper: np.ndarray) -> np.ndarray:
    """Where a demonstration went (5,): the TCP position (m, base frame) and the cos / sin of
    its yaw about the base z axis, at the first step whose gripper command closes (< 0.5)
    after an open one, else at its last step: a reach ends at its goal, a pick closes on
    its object, turned to it."""
    from sfp_ros.robot.kinematics import FR3Kinematics
    closing = np.flatnonzero((gripper[1:] < 0.5) & (gripper[:-1] >= 0.5))
    step = int(closing[0]) + 1 if len(closing) else len(arm) - 1
    pose = FR3Kinematics().tcp_pose(arm[step])
    yaw = np.arctan2(pose.rotation[1, 0], pose.rotation[0, 0])
    return np.concatenate([pose.translation, [np.cos(yaw), np.sin(yaw)]])


def _fitted_frames(episode: Episode, camera: CameraRecording, frames: np.ndarray,
                   config: DatasetConfig) -> tuple[np.ndarray, tuple[int, int]]:
    """The network inputs of one camera's given frames (fitted while reading, or now) and
    their size."""
    if camera.images is not None:  # read for this input already
        size = tuple(camera.images.shape[1:3])
        channels = 4 if config.depth else 3
        if (config.image_size and tuple(config.image_size) != size) or \
                camera.images.shape[3] != channels:
            raise ValueError(f"{episode.path} was read for a {size} input with "
                             f"{camera.images.shape[3]} channels, the dataset wants "
                             f"{config.image_size or size} with {channels}")
        return camera.images[frames], size
    images = camera.color[frames]
    size = config.image_size or tuple(images.shape[1:3])
    try:
        if config.depth:
            if camera.depth_mm is None:
                raise ValueError("needs aligned depth images (depth: true)")
            return np.stack([fit_rgbd(c, d, size)
                             for c, d in zip(images, camera.depth_mm[frames])]), size
        return np.stack([fit_image(frame, size) for frame in images]), size
    except ValueError as error:
        raise ValueError(f"{episode.path}: {error}") from error


def step_times(episode: Episode, demo_hz: float, frames: list[np.ndarray] | None = None,
               features: np.ndarray | None = None) -> np.ndarray:
    """The control steps of a recording, inside the span where every stream it needs is
    present (a `ros2 bag record` start often catches the arm before the camera's first
    frame): its setpoint stamps when they come at the demo rate (the project's recorder),
    else a demo-rate grid; a kinesthetic recording's grid spans its joint states."""
    streams = [episode.joint_time, *(frames or [])] + \
        ([] if features is None else [features])
    t = episode.setpoint_time if not episode.kinesthetic else episode.joint_time
    if any(len(s) == 0 for s in streams):
        return t[:1]  # a missing stream is reported by the caller, by name
    first = max(s[0] for s in streams)
    inside = t[t >= first - STAMP_SLACK]
    if len(inside) == 0:
        raise ValueError(f"{episode.path}: no step where every stream is present (the "
                         f"last setpoint / joint state at {t[-1]:.3f} s, all streams from "
                         f"{first:.3f} s)")
    if not episode.kinesthetic and len(inside) > 1 and \
            abs(np.median(np.diff(inside)) * demo_hz - 1.0) < 0.1:
        return inside
    # offsets from the start, not np.arange(start, ...): its step is (start + step) - start,
    # off by ~1e-7 s at wall-clock stamps (~1.7e9 s) and drifting a microsecond a second
    steps = int(np.floor((inside[-1] - inside[0]) * demo_hz + 1e-6)) + 1
    return inside[0] + np.arange(steps) / demo_hz


class WindowDataset:
    """All windows of a list of episodes, held as tensors (the datasets here are small)."""

    @classmethod
    def from_episodes(cls, episodes: list[Episode], config: DatasetConfig) -> "WindowDataset":
        """From MCAP FR3 episodes (sfp_ros.recording)."""
        return cls([fr3_episode_arrays(e, config) for e in episodes], config)

    def __init__(self, episodes: list[EpisodeArrays], config: DatasetConfig) -> None:
        if not episodes:
            raise ValueError("no episodes given")
        self.config = config
        obs_windows, traj_windows, image_windows, aux_windows = [], [], [], []
        for episode in episodes:
            obs, targets = episode.obs, episode.targets(config.target)
            if not all(np.isfinite(a).all() for a in (obs, episode.state, episode.actions)):
                raise ValueError(f"non-finite values in episode {episode.metadata}")
            steps = len(obs)
            idx = np.arange(steps)
            obs_idx = np.clip(idx[:, None] + np.arange(1 - config.obs_horizon, 1), 0, steps - 1)
            tgt_idx = np.clip(idx[:, None] + np.arange(config.t_pred + 1), 0, steps - 1)
            obs_windows.append(obs[obs_idx])
            traj_windows.append(targets[tgt_idx])
            if config.image:
                if episode.images is None or len(episode.images) < steps:
                    raise ValueError(f"episode {episode.metadata} needs one image per step")
                image_windows.append(episode.images[:steps][obs_idx])
            if config.aux_target:
                if episode.features is None or len(episode.features) < steps:
                    raise ValueError(f"episode {episode.metadata.get('path', '')} has no "
                                     f"{config.aux_target} per step (aux_target "
                                     "task_features needs the simulator's recordings)")
                aux_windows.append(episode.features[:steps][obs_idx])
        self.obs_state = torch.as_tensor(np.concatenate(obs_windows), dtype=torch.float32)
        self.trajectory = torch.as_tensor(np.concatenate(traj_windows), dtype=torch.float32)
        self.image = None
        if config.image:
            images = np.concatenate(image_windows)  # (N, H, h, w, C)
            self.image = torch.as_tensor(images).permute(0, 1, 4, 2, 3).contiguous()
        self.aux = torch.as_tensor(np.concatenate(aux_windows), dtype=torch.float32) \
            if config.aux_target else None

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
        aux = None if self.aux is None else self.aux[index]
        return Batch(self.obs_state[index], self.trajectory[index], image, aux)
