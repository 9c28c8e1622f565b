"""What a long training run shows while it runs: TensorBoard scalars and periodic validation
with the best snapshot kept (a GPU box's run is watched in TensorBoard, not read from logs).

    tensorboard --logdir out/        # loss/*, loss/validation, lr, throughput/*

Validation is the EMA policy's loss on the held-out episodes, with its own random stream so
that validating never changes the training's (a resumed run validates at the same steps and
ends with the same weights).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from sfp_ros.policy.dataset import WindowDataset

BEST = "best.safetensors"
LOG_EVERY = 10  # steps between TensorBoard points: one event write per point


@torch.no_grad()
def validation_loss(policy: torch.nn.Module, val: WindowDataset, device: torch.device) -> float:
    """The mean loss over every held-out window, on a fixed noise stream (seed 0)."""
    was_training = policy.training
    policy.eval()
    devices = [device] if device.type == "cuda" else []
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(0)
        index = torch.arange(len(val))
        loss = float(np.mean([float(policy(val.batch(chunk).to(device))[0])
                              for chunk in index.split(512)]))
    policy.train(was_training)
    return loss


@dataclass
class Best:
    """The lowest validation loss so far and its step (kept in the resume state)."""

    loss: float = math.inf
    step: int = 0


@dataclass
class TrainMonitor:
    """TensorBoard scalars (rank 0) and every val_every steps a validation, which says
    when the EMA policy is the best so far (the caller keeps it)."""

    out: Path
    val: WindowDataset | None
    val_every: int
    tensorboard: bool
    best: Best = field(default_factory=Best)
    last: tuple[int, float] | None = None  # the latest validation: step, loss
    _writer: Any = None
    _since: tuple[int, float] = (0, 0.0)

    def start(self, step: int) -> None:
        """Open the event file; after a resume, events past ``step`` are dropped."""
        if self.tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter  # seconds: lazily
            except ImportError as error:
                raise RuntimeError("TensorBoard logging needs the tensorboard package "
                                   "(pip install tensorboard==2.21.0), or train with "
                                   "--tensorboard false") from error
            self._writer = SummaryWriter(str(self.out / "tensorboard"),
                                         purge_step=step + 1 if step else None,
                                         flush_secs=10)
        self._since = (step, time.perf_counter())

    def after_step(self, step: int, parts: dict[str, float], lr: float, batch_size: int,
                   ema: torch.nn.Module, device: torch.device) -> bool:
        """Called with the 1-based number of optimiser steps done; True when this step
        validated as the best so far."""
        if self._writer is not None and step % LOG_EVERY == 0:
            for name, value in parts.items():
                self._writer.add_scalar(f"loss/{name}", value, step)
            self._writer.add_scalar("lr", lr, step)
            first, then = self._since
            now = time.perf_counter()
            steps_per_s = (step - first) / max(now - then, 1e-9)
            self._writer.add_scalar("throughput/steps_per_s", steps_per_s, step)
            self._writer.add_scalar("throughput/samples_per_s", steps_per_s * batch_size, step)
            self._since = (step, now)
        if self.val is not None and self.val_every and step % self.val_every == 0:
            return self.validate(step, ema, device)
        return False

    def validate(self, step: int, ema: torch.nn.Module, device: torch.device) -> bool:
        """Validate now; True when the loss is the lowest so far."""
        loss = validation_loss(ema, self.val, device)
        self.last = (step, loss)
        if self._writer is not None:
            self._writer.add_scalar("loss/validation", loss, step)
        if loss < self.best.loss:
            self.best = Best(loss, step)
            return True
        return False

    def final(self, step: int, ema: torch.nn.Module, device: torch.device) -> bool:
        """Validate the finished run unless its last step already was (True: best)."""
        if self.val is None or (self.last and self.last[0] == step):
            return False
        return self.validate(step, ema, device)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
