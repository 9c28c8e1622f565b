"""`train`: fit one method variant on recorded episodes; runs as is under torchrun (DDP).

    train --data data/state/reach --variant sfp_state --steps 3000 --out out/reach/sfp_state
    torchrun --nproc_per_node=2 -m sfp_ros.policy.train ...   (gloo on CPU, nccl on GPU)

The global batch is split across ranks, so N processes give the same optimisation semantics
as one. Rank 0 keeps the EMA weights, writes the checkpoint, the loss plot and a JSON log.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import time
import typing
from datetime import timedelta
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
import yaml
from diffusers.optimization import get_cosine_schedule_with_warmup
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn
from tqdm import tqdm

from sfp_ros.core.horizons import OBS_HORIZON, T_CHUNK, T_PRED
from sfp_ros.core.normalizer import MinMaxNormalizer
from sfp_ros.policy.auxiliary import FeatureAuxiliary
from sfp_ros.policy.base import Policy, PolicyConfig
from sfp_ros.policy.dataset import (AUX_TARGETS, HAND_RATE, DatasetConfig, WindowDataset,
                                    fr3_episode_arrays)
from sfp_ros.recording.arrays import EpisodeArrays, read_array_folder
from sfp_ros.policy.encoders import EncoderConfig
from sfp_ros.policy.io import build_policy, save_policy
from sfp_ros.policy.monitor import BEST, Best, TrainMonitor
from sfp_ros.policy.precision import PRECISIONS, Precision
from sfp_ros.policy.variants import variant
from sfp_ros.recording.episode import Episode, describe, read_folder
from sfp_ros.recording.pusht_zarr import is_zarr, read_pusht_zarr
from sfp_ros.robot import pusher
from sfp_ros.robot.camera import parse_size
from sfp_ros.robot.checkpoint_meta import CameraContract, CheckpointMeta
from sfp_ros.robot.fr3 import ARM_JOINTS, FINGER_JOINTS
from sfp_ros.robot.topics import CAMERA


@dataclass(frozen=True)
class TrainConfig:
    """Attributes (all settable from YAML or the command line):
        data: folder of *.mcap episodes (or .npz arrays, or Push-T's zarr store).
        out: output folder (policy.safetensors, loss.png).
        variant: method variant name (sfp_state, dp_ddpm, ...).
        image: the colour image as an observation.
        features: the task features as an observation; None: the data's own state
            observation (on for Push-T's store and .npz arrays, off for FR3 recordings:
            a robot has no /sfp/task_features, only the simulator publishes them).
        depth: the aligned depth image as a fourth image channel.
        cameras: the cameras the image input holds, by realsense-ros camera name,
            comma-separated ("camera": the external one; "camera,wrist": with the wrist
            camera's frames too, each camera its own encoder).
        demo_hz: resample recordings without episode metadata (rosbag2 from the robot)
            to this control rate (Hz).
        gripper_rate: the fastest the recorded gripper command may change, per second
            (default: the Franka Hand's, 1.25; None: as recorded). A button's step is a
            ramp the fingers can follow (sfp_ros.policy.dataset.DatasetConfig).
        image_size: network input "WxH" (e.g. "96x96"): recorded frames are fitted to it
            by the pipeline policy_node applies to the camera (None: the recorded size).
        image_shift: random-shift augmentation of the images, pixels (0: none).
        aux_weight: weight of a training-only target for the image encoder: each frame's
            embedding regresses aux_target (sfp_ros.policy.auxiliary); 0: off. Needs image.
        aux_target: "keypoint" (where each demonstration went, by forward kinematics of
            its own joint states: any recording has it) or "task_features" (the
            simulator's object pose: a robot has none).
        steps, batch_size, lr, weight_decay, warmup_steps, ema_decay: optimisation.
        hidden_dim, num_blocks: head size (same for every method).
        episodes: train and validate on the first this many episodes only (0: all).
        val_episodes: episodes held out (the normaliser never sees them).
        val_every: every this many steps the EMA policy's loss on the held-out episodes
            (TensorBoard loss/validation); the lowest is kept as <out>/best.safetensors
            (0: validate once, at the end).
        tensorboard: write loss, validation, learning rate and throughput scalars to
            <out>/tensorboard/ (`tensorboard --logdir <out>`).
        precision: "auto" (bf16 autocast on a GPU that has it, fp16 with loss scaling on
            one that does not, fp32 on a CPU), or "fp32", "bf16", "fp16".
        compile: compile the image encoders' forward with torch.compile (a minute's
            compilation at the start; the encoder is most of an image step, but on this
            CPU compiling gave 0.96x: docs/performance.md "Image training throughput").
            The weights are the same modules, so checkpoints do not change.
        save_every: also write the EMA weights every this many steps to
            <out>/snapshots/step_NNNNNN.safetensors, and the whole training state to
            <out>/resume/ (0: only the final policy).
        resume: go on from <out>/resume/ (after a crash): the same weights as a run that
            never stopped.
        keep_failed: also train on episodes labelled unsuccessful (skipped by default).
        pusht_protocol: for Push-T's store, whose conventions the data takes (observation
            layout, action; sfp_ros.robot.pusher.PROTOCOLS): "diffusion_policy" (task
            "pusht") or "sfp_authors" (task "pusht_sfp").
        dry_run: describe the data (per episode: duration, stream rates, dropped frames,
            action range; <out>/dataset.png) and stop before training.
        seed, device ("auto": cuda when available; under torchrun each process takes the
            GPU of its LOCAL_RANK).
    """

    data: str
    out: str
    variant: str = "sfp_state"
    image: bool = False
    features: bool | None = None
    depth: bool = False
    cameras: str = CAMERA
    demo_hz: float | None = None
    gripper_rate: float | None = HAND_RATE
    image_size: str | None = None
    image_shift: int = 0
    aux_weight: float = 0.0
    aux_target: str = "keypoint"
    steps: int = 3000
    batch_size: int = 256
    lr: float = 1e-3
    weight_decay: float = 1e-6
    warmup_steps: int = 100
    ema_decay: float = 0.995
    hidden_dim: int = 256
    num_blocks: int = 3
    t_pred: int = T_PRED
    t_chunk: int = T_CHUNK
    obs_horizon: int = OBS_HORIZON
    episodes: int = 0
    val_episodes: int = 5
    val_every: int = 500
    tensorboard: bool = True
    precision: str = "auto"
    compile: bool = False
    save_every: int = 0
    seed: int = 0
    device: str = "auto"
    keep_failed: bool = False
    pusht_protocol: str = "diffusion_policy"
    dry_run: bool = False
    resume: bool = False
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        variant(self.variant)
        self.input_size()  # validates
        pusher.protocol_named(self.pusht_protocol)
        if self.camera_names() != (CAMERA,) and not self.image:
            raise ValueError(f"cameras {self.cameras!r} need image: true")
        if self.steps < 1 or self.batch_size < 1 or not self.lr > 0:
            raise ValueError("steps, batch_size and lr must be positive")
        if not 0.0 <= self.ema_decay < 1.0:
            raise ValueError(f"ema_decay must be in [0, 1), got {self.ema_decay}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {self.precision!r}")
        if self.val_every < 0 or self.save_every < 0:
            raise ValueError("val_every and save_every must be >= 0")
        if self.aux_target not in AUX_TARGETS[1:]:
            raise ValueError(f"aux_target must be one of {AUX_TARGETS[1:]}, got "
                             f"{self.aux_target!r}")
        if self.aux_weight < 0 or (self.aux_weight and not self.image):
            raise ValueError(f"aux_weight must be >= 0 and needs image: true, got "
                             f"{self.aux_weight} with image {self.image}")

    def camera_names(self) -> tuple[str, ...]:
        return tuple(name.strip() for name in self.cameras.split(","))

    def input_size(self) -> tuple[int, int] | None:
        """image_size as (h, w)."""
        return None if self.image_size is None else parse_size(self.image_size, "image_size")


def _distributed() -> tuple[int, int]:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo",
                                timeout=timedelta(minutes=5))  # fail instead of hanging
    return (dist.get_rank() if world > 1 else 0), world


def device_name(name: str, local_rank: int, cuda_devices: int) -> str:
    """The device of one process: under torchrun each takes the GPU of its LOCAL_RANK on its
    machine ("auto" and a bare "cuda" alike: a bare "cuda" put every rank on GPU 0);
    "cuda:N" and "cpu" are taken as given."""
    if name == "auto":
        name = "cuda" if cuda_devices else "cpu"
    if name == "cuda":
        if not cuda_devices:
            raise ValueError("device cuda asked for, but torch sees no CUDA device")
        name = f"cuda:{local_rank % cuda_devices}"
    return name


def _device(name: str) -> torch.device:
    count = torch.cuda.device_count() if torch.cuda.is_available() else 0
    device = torch.device(device_name(name, int(os.environ.get("LOCAL_RANK", "0")), count))
    if device.type == "cuda":
        torch.cuda.set_device(device)
    return device


def _plot(losses: list[float], path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    steps = np.arange(1, len(losses) + 1)
    window = max(1, len(losses) // 50)
    smooth = np.convolve(losses, np.ones(window) / window, mode="valid")
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.semilogy(steps, losses, alpha=0.3, label="batch")
    ax.semilogy(steps[window - 1:], smooth, label=f"mean of {window}")
    ax.set(xlabel="step", ylabel="loss", title=title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


@dataclass
class TrainRun:
    """Everything one training run is made of (built once per rank by build_run)."""

    config: TrainConfig
    rank: int
    world: int
    device: torch.device
    data: WindowDataset
    val: WindowDataset | None
    train_episodes: int
    policy: Policy
    ema: AveragedModel
    trainable: nn.Module  # the policy, or the policy with its training-only auxiliary head
    model: nn.Module  # trainable, wrapped for data parallelism when world > 1
    optimizer: torch.optim.Optimizer
    schedule: Any
    sampler: torch.Generator
    described: dict[str, Any]  # the checkpoint's contract (CheckpointMeta.to_dict)
    precision: Precision
    monitor: TrainMonitor  # rank 0 validates and logs; the others' monitor is idle

    def metadata(self, **training: Any) -> dict[str, Any]:
        """The checkpoint's metadata: its contract and this run's record."""
        return {**self.described, "training": {**self.described["training"],
                                               **asdict(self.config), **training}}


@dataclass
class TrainLog:
    """Per step, the parts of the loss (averaged over ranks): "policy" always, "aux" with
    the auxiliary target; seconds the loop took."""

    parts: dict[str, list[float]] = field(default_factory=dict)
    seconds: float = 0.0


def train(config: TrainConfig) -> Path:
    """Train and write <out>/policy.safetensors (EMA weights); returns its path (with
    dry_run: describe the data, write <out>/dataset.png and return its path)."""
    if config.dry_run:
        return describe_data(config)
    run = build_run(config)
    log = train_loop(run)
    spread = _finish_distributed(run)
    return save_run(run, log, spread)


def describe_data(config: TrainConfig) -> Path:
    """Per episode what training would see (sfp_ros.policy.dataset_info), and a plot."""
    from sfp_ros.policy import dataset_info
    dcfg = dataset_config(config)
    if is_recording_folder(config.data):
        episodes = read_recordings(config.data, dcfg, config.episodes or None,
                                   config.keep_failed)
        arrays = [fr3_episode_arrays(e, dcfg) for e in episodes]
        dataset_info.print_table([dataset_info.describe_episode(e, a)
                                  for e, a in zip(episodes, arrays)])
    else:
        arrays, _ = load_episodes(config.data, dcfg, config.episodes or None,
                                  pusht_protocol=config.pusht_protocol)
    steps = sum(len(a.actions) for a in arrays)
    path = Path(config.out) / "dataset.png"
    dataset_info.plot(arrays, path)
    print(f"[dataset] {len(arrays)} episodes, {steps} steps ({config.val_episodes} held out "
          f"for validation); plot {path}")
    return path


def build_run(config: TrainConfig) -> TrainRun:
    """Data, normalisers, policy, EMA, optimiser and schedule of one rank."""
    rank, world = _distributed()
    device = _device(config.device)
    if config.batch_size % world:
        raise ValueError(f"batch_size {config.batch_size} must divide by {world} processes")
    spec = variant(config.variant)
    dcfg = dataset_config(config)
    episodes, fr3 = load_episodes(config.data, dcfg, config.episodes or None,
                                  config.keep_failed, config.pusht_protocol)
    if len(episodes) <= config.val_episodes:
        raise ValueError(f"{config.data}: {len(episodes)} episodes, need > val_episodes")
    train_eps = episodes[config.val_episodes:]
    val_eps = episodes[: config.val_episodes]
    data = WindowDataset(train_eps, dcfg)
    val = WindowDataset(val_eps, dcfg) if val_eps else None
    obs_norm = MinMaxNormalizer.fit(data.obs_state)
    act_norm = MinMaxNormalizer.fit(data.trajectory)
    pcfg = PolicyConfig(
        method=spec.method, action_dim=data.action_dim,
        encoder=EncoderConfig(obs_dim=data.obs_dim, obs_horizon=config.obs_horizon,
                              image_shape=data.image_shape,
                              image_shift=config.image_shift,
                              cameras=len(dcfg.cameras) if config.image else 1),
        t_pred=config.t_pred, t_chunk=config.t_chunk, hidden_dim=config.hidden_dim,
        num_blocks=config.num_blocks, params={**spec.params, **config.params})
    torch.manual_seed(config.seed)  # identical initial weights on every rank
    policy = build_policy(pcfg, obs_norm, act_norm).to(device)
    ema = AveragedModel(policy, multi_avg_fn=get_ema_multi_avg_fn(config.ema_decay),
                        use_buffers=True)
    if config.compile and policy.encoder.image is not None:  # after EMA's eager copy
        for encoder in (policy.encoder.image, *policy.encoder.other_cameras):
            encoder.compile()
    trainable = FeatureAuxiliary(policy, MinMaxNormalizer.fit(data.aux),
                                 config.aux_weight).to(device) if config.aux_weight else policy
    model = DistributedDataParallel(trainable) if world > 1 else trainable
    optimizer = torch.optim.AdamW(trainable.parameters(), lr=config.lr,
                                  weight_decay=config.weight_decay)
    schedule = get_cosine_schedule_with_warmup(optimizer, config.warmup_steps, config.steps)
    torch.manual_seed(config.seed + 1000 * rank)  # per-rank batch and noise streams
    sampler = torch.Generator().manual_seed(config.seed + 1000 * rank)
    described = checkpoint_meta(config, spec.method, dcfg, data, episodes, fr3).to_dict()
    lead = rank == 0
    monitor = TrainMonitor(Path(config.out), val if lead else None, config.val_every,
                           config.tensorboard and lead)
    return TrainRun(config, rank, world, device, data, val, len(train_eps), policy, ema,
                    trainable, model, optimizer, schedule, sampler, described,
                    Precision.of(config.precision, device), monitor)


def _save_best(run: TrainRun) -> None:
    """<out>/best.safetensors: the EMA policy of the lowest validation loss so far."""
    best = run.monitor.best
    save_policy(Path(run.config.out) / BEST, run.ema.module,
                run.metadata(step=best.step, val_loss=best.loss))


def train_loop(run: TrainRun) -> TrainLog:
    """config.steps optimiser steps (EMA snapshots every save_every on rank 0)."""
    config, log = run.config, TrainLog()
    per_rank = config.batch_size // run.world
    start = time.perf_counter()
    bar = tqdm(total=config.steps, desc=f"train {config.variant}", disable=run.rank != 0,
               mininterval=1.0)
    first = resume_state(run, log) if config.resume else 0
    bar.update(first)
    run.monitor.start(first)
    for step in range(first, config.steps):
        if config.save_every and step and step % config.save_every == 0 and step != first:
            if run.rank == 0:
                save_policy(Path(config.out) / "snapshots" / f"step_{step:06d}.safetensors",
                            run.ema.module,
                            run.metadata(step=step, seconds=time.perf_counter() - start))
            save_state(run, log, step)
        index = torch.randint(len(run.data), (per_rank,), generator=run.sampler)
        with run.precision.autocast():
            loss, parts = run.model(run.data.batch(index).to(run.device))
        run.precision.step(loss, run.optimizer)
        run.schedule.step()
        run.ema.update_parameters(run.policy)
        names = sorted(parts)
        logged = torch.stack([parts[name] for name in names])
        if run.world > 1:
            dist.all_reduce(logged)
            logged /= run.world
        for name, value in zip(names, logged.tolist()):
            log.parts.setdefault(name, []).append(value)
        policy_loss = log.parts["policy"][-1]
        if not math.isfinite(policy_loss):
            raise FloatingPointError(f"loss became {policy_loss} at step {step + 1}")
        if run.monitor.after_step(step + 1, {n: log.parts[n][-1] for n in names},
                                  run.schedule.get_last_lr()[0], config.batch_size,
                                  run.ema.module, run.device):
            _save_best(run)
        bar.update(1)
        bar.set_postfix(loss=f"{policy_loss:.4f}", refresh=False)
    bar.close()
    log.seconds = time.perf_counter() - start
    return log


def _state_path(run: TrainRun) -> Path:
    return Path(run.config.out) / "resume" / f"rank_{run.rank}.pt"


def save_state(run: TrainRun, log: TrainLog, step: int) -> None:
    """Everything a run needs to go on after a crash as if it had not stopped: weights,
    EMA, optimiser, schedule, this rank's random streams and the losses so far."""
    path = _state_path(run)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {"step": step, "model": run.trainable.state_dict(), "ema": run.ema.state_dict(),
             "optimizer": run.optimizer.state_dict(), "schedule": run.schedule.state_dict(),
             "torch_rng": torch.get_rng_state(), "sampler": run.sampler.get_state(),
             "cuda_rng": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
             "scaler": run.precision.scaler.state_dict(), "best": asdict(run.monitor.best),
             "losses": log.parts}
    tmp = path.with_suffix(".tmp")
    torch.save(state, tmp)
    tmp.replace(path)  # a crash while saving keeps the previous state


def resume_state(run: TrainRun, log: TrainLog) -> int:
    """Restore the last saved state (save_every); returns its step (0: none saved yet)."""
    path = _state_path(run)
    if not path.exists():
        print(f"[train] nothing to resume in {path.parent}: starting at step 0")
        return 0
    state = torch.load(path, map_location=run.device, weights_only=False)
    run.trainable.load_state_dict(state["model"])
    run.ema.load_state_dict(state["ema"])
    run.optimizer.load_state_dict(state["optimizer"])
    run.schedule.load_state_dict(state["schedule"])
    torch.set_rng_state(state["torch_rng"].cpu())
    run.sampler.set_state(state["sampler"].cpu())
    if state["cuda_rng"]:
        torch.cuda.set_rng_state_all(state["cuda_rng"])
    if state["scaler"]:
        run.precision.scaler.load_state_dict(state["scaler"])
    run.monitor.best = Best(**state["best"])
    log.parts = {k: list(v) for k, v in state["losses"].items()}
    print(f"[train] resumed at step {state['step']} from {path}")
    return int(state["step"])


def _finish_distributed(run: TrainRun) -> float:
    """DDP keeps every rank's weights identical: measure the spread, then tear gloo / nccl
    down (before saving); 0 on one process."""
    if run.world == 1:
        return 0.0
    flat = torch.cat([p.detach().flatten() for p in run.policy.parameters()]).cpu()
    gathered = [torch.zeros_like(flat) for _ in range(run.world)]
    dist.all_gather(gathered, flat)
    spread = float(max((g - flat).abs().max() for g in gathered))
    dist.barrier()  # every rank has finished its collectives
    dist.destroy_process_group()
    return spread


def save_run(run: TrainRun, log: TrainLog, rank_spread: float) -> Path:
    """policy.safetensors (the EMA policy alone: no auxiliary head), loss.png and
    train_log.json on rank 0; the policy's path on every rank."""
    config = run.config
    out = Path(config.out)
    path = out / "policy.safetensors"
    if run.rank != 0:
        return path
    losses = log.parts["policy"]
    ema_policy = run.ema.module.eval()
    if run.monitor.final(config.steps, ema_policy, run.device) and config.val_every:
        _save_best(run)
    run.monitor.close()
    val_loss = run.monitor.last[1] if run.monitor.last else None
    best = run.monitor.best
    metadata = run.metadata(world_size=run.world, seconds=log.seconds,
                            rank_weight_spread=rank_spread, precision=run.precision.name,
                            final_loss=float(np.mean(losses[-50:])), val_loss=val_loss,
                            best_step=best.step if run.val else None,
                            best_val_loss=best.loss if run.val else None,
                            train_windows=len(run.data), train_episodes=run.train_episodes)
    if "aux" in log.parts:
        metadata["training"].update(aux_final_loss=float(np.mean(log.parts["aux"][-50:])),
                                    aux_val_rmse=_aux_rmse(run.trainable, run.val, run.device))
    save_policy(path, ema_policy, metadata)
    _plot(losses, out / "loss.png", f"{config.variant} on {metadata['task']}")
    (out / "train_log.json").write_text(json.dumps(
        {"losses": losses, **metadata["training"]}, indent=1))
    print(f"[train] {config.variant}: {config.steps} steps in {log.seconds:.1f} s, "
          f"final loss {metadata['training']['final_loss']:.4f}, val loss "
          f"{val_loss if val_loss is None else round(val_loss, 4)} -> {path}")
    return path


def checkpoint_meta(config: TrainConfig, method: str, dcfg: DatasetConfig,
                    data: WindowDataset, episodes: list[EpisodeArrays],
                    fr3: bool) -> CheckpointMeta:
    """What the checkpoint promises its users: rates, observation layout, camera, seeds."""
    first = episodes[0].metadata
    return CheckpointMeta(
        task=str(first.get("task", "unknown")), variant=config.variant, method=method,
        t_chunk=config.t_chunk, demo_hz=float(first.get("control_hz", 10.0)),
        # obs = task features, then the action-space state (FR3: joints + gripper)
        obs_dim=data.obs_dim, features_dim=data.obs_dim - data.action_dim,
        image_shape=data.image_shape, obs_horizon=dcfg.obs_horizon, t_pred=dcfg.t_pred,
        target=dcfg.target, uses_image=dcfg.image, uses_features=dcfg.features,
        aux_target=dcfg.aux_target, depth=dcfg.depth,
        arm_joints=ARM_JOINTS if fr3 else None,  # what policy_node checks on the robot
        gripper_joint=FINGER_JOINTS[0] if fr3 else None,
        cameras=camera_contracts(episodes) if config.image else (),
        # the simulated camera's rate and latency: the evaluation's too
        camera_timing=first.get("camera_timing") if config.image else None,
        episode_seeds=tuple(episode_seeds(episodes)), dataset=asdict(dcfg))


def camera_contracts(episodes: list[EpisodeArrays]) -> tuple[CameraContract, ...]:
    """Each camera of the network's input: name, camera matrix (None for recordings without
    camera_info) and frame; ValueError if the recordings disagree (another camera or
    resolution)."""
    listed = [e.metadata.get("cameras") for e in episodes]
    if any(not cameras for cameras in listed):  # arrays from elsewhere: no camera contract
        return (CameraContract(CAMERA),)
    out = []
    for index, first in enumerate(listed[0]):
        name = first["name"]
        views = [cameras[index] for cameras in listed]
        frames = {tuple(v["frame"] or ()) for v in views}
        if len(frames) > 1 or any(v["name"] != name for v in views):
            raise ValueError(f"the recordings' frames of camera {name!r} differ "
                             f"{sorted(frames)}: one camera, one resolution")
        ks = [v["k"] for v in views]
        if any(k is None for k in ks):
            k = None
        elif any(not np.allclose(k, ks[0], rtol=1e-3, atol=1e-3) for k in ks):
            raise ValueError(f"the recordings' camera_info of camera {name!r} differ: one "
                             "camera, one resolution")
        else:
            k = ks[0]
        out.append(CameraContract(name, k, tuple(first["frame"]) if first["frame"] else None))
    return tuple(out)


def episode_seeds(episodes: list[EpisodeArrays]) -> list[int]:
    """The simulator seeds of the episodes trained or validated on (recordings from a robot
    have none): evaluation and demos refuse to reuse them."""
    return sorted({int(e.metadata["seed"]) for e in episodes if "seed" in e.metadata})


def is_recording_folder(folder: str) -> bool:
    """MCAP FR3 recordings (the project's, or `ros2 bag record` directories)."""
    return any(Path(folder).glob("*.mcap")) or any(Path(folder).glob("*/metadata.yaml"))


def dataset_config(config: TrainConfig) -> DatasetConfig:
    """The windows a run trains on (features None resolved from the data's kind)."""
    features = config.features
    if features is None:
        features = not is_recording_folder(config.data)
    return DatasetConfig(obs_horizon=config.obs_horizon, t_pred=config.t_pred,
                         target=variant(config.variant).target, image=config.image,
                         features=features, demo_hz=config.demo_hz,
                         gripper_rate=config.gripper_rate,
                         image_size=config.input_size(), depth=config.depth,
                         cameras=config.camera_names(),
                         aux_target=config.aux_target if config.aux_weight > 0 else "")


def read_recordings(folder: str, config: DatasetConfig, limit: int | None,
                    keep_failed: bool) -> list[Episode]:
    """A folder's FR3 recordings read for the network input (frames fitted as they are read,
    colour paired with depth only when the input has a depth channel)."""
    return read_folder(folder, load_images=config.image, keep_failed=keep_failed,
                       image_size=config.image_size if config.image else None,
                       depth=config.depth if config.image else False, limit=limit,
                       cameras=config.cameras)


def load_episodes(folder: str, config: DatasetConfig, limit: int | None = None,
                  keep_failed: bool = False, pusht_protocol: str = "diffusion_policy"
                  ) -> tuple[list[EpisodeArrays], bool]:
    """Episodes of a folder: MCAP FR3 recordings, Push-T's zarr store, or .npz arrays of any
    other task. Recordings are read for the network input (frames fitted as they are read),
    bad files and unsuccessful episodes skipped with a line each (read_folder).

    Returns the (first ``limit``) episodes and whether they are FR3 episodes."""
    if is_zarr(folder):
        return read_pusht_zarr(folder, config.image, config.features, limit,
                               pusher.protocol_named(pusht_protocol)), False
    if is_recording_folder(folder):
        episodes = read_recordings(folder, config, limit, keep_failed)
        streams = ", ".join(f"{topic} {s['messages']} msgs at {s['rate_hz']:g} Hz"
                            for topic, s in describe(episodes[0]).items())
        print(f"[train] {len(episodes)} recordings; the first has: {streams}")
        return [fr3_episode_arrays(e, config) for e in episodes], True
    return read_array_folder(folder, load_images=config.image)[:limit], False


@torch.no_grad()
def _aux_rmse(aux: FeatureAuxiliary, val: WindowDataset | None,
              device: torch.device) -> list[float] | None:
    """Per-feature RMSE of the auxiliary head on the held-out episodes (recorded units)."""
    if val is None:
        return None
    aux.eval()
    return aux.feature_rmse(val.batch(torch.arange(min(len(val), 2048))).to(device))


def load_config(path: str | None, overrides: dict[str, Any]) -> TrainConfig:
    """YAML file (optional) with command-line values on top; unknown keys are errors."""
    values: dict[str, Any] = {}
    if path:
        loaded = yaml.safe_load(Path(path).read_text()) or {}
        if not isinstance(loaded, dict):
            raise ValueError(f"{path}: expected a mapping of training parameters")
        values.update(loaded)
    values.update({k: v for k, v in overrides.items() if v is not None})
    known = {f.name for f in fields(TrainConfig)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown training parameters {unknown}; known: {sorted(known)}")
    return TrainConfig(**values)


def _flag(text: str) -> bool:
    if text.lower() in ("1", "true", "yes"):
        return True
    if text.lower() in ("0", "false", "no"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def argument_types() -> dict[str, Any]:
    """Each TrainConfig field's command-line parser, from its resolved type hint (the
    annotations are strings here; an optional field parses as its inner type)."""
    parsers = {bool: _flag, int: int, float: float, str: str}
    kinds = {}
    for name, hint in typing.get_type_hints(TrainConfig).items():
        if name == "params":
            continue
        inner = [a for a in typing.get_args(hint) if a is not type(None)] or [hint]
        if len(inner) != 1 or inner[0] not in parsers:
            raise TypeError(f"TrainConfig.{name}: no command-line parser for {hint}")
        kinds[name] = parsers[inner[0]]
    return kinds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", help="YAML file of TrainConfig fields")
    for name, kind in argument_types().items():
        parser.add_argument(f"--{name.replace('_', '-')}", dest=name, type=kind)
    args = vars(parser.parse_args(argv))
    config = load_config(args.pop("config"), args)
    train(config)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
