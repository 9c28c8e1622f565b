"""What a checkpoint promises the robot it drives: one typed contract, written by `train` and
read by the node, the evaluation and the benchmark through `CheckpointMeta.from_dict`.

On disk (the safetensors header, beside the policy's own config) it keeps the sections it has
always had: robot (rates, observation layout, camera), dataset (windows), task, variant and
training (the run's settings, its cost, the episode seeds it saw).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from sfp_ros.core.horizons import T_CHUNK
from sfp_ros.robot import topics


def substeps_per_action(control_rate: float, demo_hz: float) -> int:
    """Control ticks per demo action at control_rate (SFP: Euler steps of the flow; chunk
    methods: linear between their actions); ValueError unless control_rate is an integer
    multiple of the demo rate."""
    ratio = control_rate / demo_hz
    substeps = int(round(ratio))
    if substeps < 1 or abs(ratio - substeps) > 1e-6:
        raise ValueError(f"control_rate {control_rate:g} Hz must be an integer multiple "
                         f"of the demo rate {demo_hz:g} Hz")
    return substeps


@dataclass(frozen=True)
class CameraContract:
    """One camera of an image policy: its realsense-ros name (its topics), the camera matrix
    of the network's input (None: recordings without camera_info) and the (h, w) frame it
    was recorded at."""

    name: str
    k: list[list[float]] | None = None
    frame: tuple[int, int] | None = None

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "CameraContract":
        frame = data.get("frame")
        return cls(str(data["name"]), data.get("k"),
                   tuple(int(v) for v in frame) if frame else None)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "k": self.k,
                "frame": list(self.frame) if self.frame else None}


@dataclass(frozen=True)
class CheckpointMeta:
    """Attributes:
        task, variant: what it was trained on and as which method variant.
        method: the policy class ("sfp", "diffusion", ...); t_chunk: actions per chunk.
        demo_hz: control steps per second of the demonstrations (the policy's action rate).
        obs_dim: observation size = features_dim task features + the action-space state.
        image_shape: (C, h, w) of the network's image input, or None.
        obs_horizon, t_pred, target: the training windows (target "state" or "action").
        uses_image, uses_features, depth: what the observation holds.
        aux_target: the image encoder's training-only target ("": none, "task_features":
            the simulator's object pose, "keypoint": from the demonstration itself).
        arm_joints, gripper_joint: the robot's joint names (None: not an FR3 checkpoint).
        cameras: the image's cameras in channel order (name, input K, recorded frame; the
            first is camera_k / camera_frame).
        camera_timing: the simulated camera's {"rate", "latency"} (None: a real camera's).
        episode_seeds: simulator seeds trained or validated on (evaluations must avoid them).
        train_seconds: training wall time; training: the run's whole record.
    """

    task: str
    variant: str
    method: str
    t_chunk: int
    demo_hz: float
    obs_dim: int
    features_dim: int
    image_shape: tuple[int, int, int] | None
    obs_horizon: int
    t_pred: int
    target: str
    uses_image: bool
    uses_features: bool
    aux_target: str = ""
    depth: bool = False
    arm_joints: tuple[str, ...] | None = None
    gripper_joint: str | None = None
    cameras: tuple[CameraContract, ...] = ()
    camera_timing: dict[str, float] | None = None
    episode_seeds: tuple[int, ...] = ()
    train_seconds: float = float("nan")
    training: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    dataset: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_dict(cls, metadata: dict[str, Any]) -> "CheckpointMeta":
        """The one reader of a checkpoint's metadata; ValueError naming what is missing."""
        try:
            robot, dataset = metadata["robot"], metadata["dataset"]
            policy = metadata.get("policy", {})
            training = metadata.get("training", {})
            action_dim = int(policy.get("action_dim", 8))
            image_shape = robot.get("image_shape")
            frame = robot.get("camera_frame")
            cameras = tuple(CameraContract.from_dict(c) for c in robot.get("cameras") or ())
            if not cameras and image_shape:  # written before cameras were listed: one camera
                cameras = (CameraContract(topics.CAMERA, robot.get("camera_k"),
                                          tuple(int(v) for v in frame) if frame else None),)
            return cls(
                task=str(metadata.get("task", "unknown")),
                variant=str(metadata.get("variant", "policy")),
                method=str(policy.get("method", "sfp")),
                t_chunk=int(policy.get("t_chunk", T_CHUNK)),  # older files: the default
                demo_hz=float(robot["control_hz"]), obs_dim=int(robot["obs_dim"]),
                features_dim=int(robot.get("features_dim", int(robot["obs_dim"]) - action_dim)),
                image_shape=tuple(int(v) for v in image_shape) if image_shape else None,
                obs_horizon=int(dataset["obs_horizon"]), t_pred=int(dataset["t_pred"]),
                target=str(dataset["target"]), uses_image=bool(dataset["image"]),
                uses_features=bool(dataset["features"]),
                aux_target=str(dataset.get("aux_target")  # older files: a flag
                               or ("task_features" if dataset.get("aux_features") else "")),
                depth=bool(dataset.get("depth", False)),
                arm_joints=tuple(robot["arm_joints"]) if robot.get("arm_joints") else None,
                gripper_joint=robot.get("gripper_joint"),
                cameras=cameras,
                camera_timing=robot.get("camera_timing"),
                episode_seeds=tuple(int(s) for s in training.get("episode_seeds") or ()),
                train_seconds=float(training.get("seconds", float("nan"))),
                training=dict(training), dataset=dict(dataset))
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"checkpoint metadata incomplete or malformed: {error!r}") \
                from error

    def to_dict(self) -> dict[str, Any]:
        """The sections written into the checkpoint (the policy writes its own config)."""
        robot: dict[str, Any] = {
            "control_hz": self.demo_hz, "obs_dim": self.obs_dim,
            "features_dim": self.features_dim,
            "image_shape": list(self.image_shape) if self.image_shape else None}
        if self.arm_joints is not None:
            robot.update(arm_joints=list(self.arm_joints), gripper_joint=self.gripper_joint)
        if self.uses_image:
            robot.update(camera_k=self.camera_k,
                         camera_frame=list(self.camera_frame) if self.camera_frame else None,
                         cameras=[c.to_dict() for c in self.cameras])
            if self.camera_timing:
                robot["camera_timing"] = dict(self.camera_timing)
        return {"robot": robot, "dataset": dict(self.dataset), "task": self.task,
                "variant": self.variant,
                "training": {**self.training, "episode_seeds": list(self.episode_seeds)}}

    @property
    def simulator_only(self) -> tuple[str, ...]:
        """Topics training read that only the simulator publishes (as an input or as a
        target): a robot user cannot train this checkpoint on their own recordings."""
        seen = self.uses_features or self.aux_target == "task_features"
        return (topics.FEATURES,) if seen else ()

    @property
    def observed_features(self) -> int | None:
        """Task features in the observation (None: the policy sees none)."""
        return self.features_dim if self.uses_features else None

    @property
    def image_size(self) -> tuple[int, int] | None:
        """(h, w) of the network's image input."""
        return None if self.image_shape is None else self.image_shape[1:]

    @property
    def camera_k(self) -> list[list[float]] | None:
        """The first camera's input camera matrix."""
        return self.cameras[0].k if self.cameras else None

    @property
    def camera_frame(self) -> tuple[int, int] | None:
        """The (h, w) the first camera was recorded at."""
        return self.cameras[0].frame if self.cameras else None

    @property
    def camera_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.cameras)

    @property
    def image_channels(self) -> int:
        """Channels of each camera's image: 3 (colour) or 4 (colour + aligned depth)."""
        return self.image_shape[0] // max(1, len(self.cameras)) if self.image_shape else 3

    def substeps(self, control_rate: float) -> int:
        """Control ticks per demo action at control_rate (see substeps_per_action)."""
        return substeps_per_action(control_rate, self.demo_hz)
