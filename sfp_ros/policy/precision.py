"""Mixed precision for training: autocast the forward, scale fp16 gradients.

bf16 keeps fp32's exponent range, so it needs no loss scaling; fp16 (GPUs without bf16,
e.g. V100, T4) does. "auto" picks what the device runs fast and safely, and full precision
on a CPU, where autocast is slower than fp32 for these small networks.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Any, ContextManager

import torch

PRECISIONS = ("auto", "fp32", "bf16", "fp16")
_DTYPES = {"bf16": torch.bfloat16, "fp16": torch.float16}


def resolve(name: str, device: torch.device) -> str:
    """The precision "auto" means on this device, or ValueError for one it cannot run."""
    if name not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {name!r}")
    if name == "auto":
        if device.type != "cuda":
            return "fp32"
        return "bf16" if torch.cuda.is_bf16_supported() else "fp16"
    if name == "fp16" and device.type != "cuda":
        raise ValueError(f"precision fp16 needs a CUDA device (this run's is {device}); "
                         "bf16 runs on a CPU")
    return name


@dataclass
class Precision:
    """One run's autocast and gradient scaler (a no-op pair for fp32)."""

    name: str
    device: torch.device
    scaler: torch.amp.GradScaler

    @classmethod
    def of(cls, name: str, device: torch.device) -> "Precision":
        resolved = resolve(name, device)
        scaler = torch.amp.GradScaler(device.type, enabled=resolved == "fp16")
        return cls(resolved, device, scaler)

    def autocast(self) -> ContextManager[Any]:
        if self.name == "fp32":
            return contextlib.nullcontext()
        return torch.autocast(self.device.type, dtype=_DTYPES[self.name])

    def step(self, loss: torch.Tensor, optimizer: torch.optim.Optimizer) -> None:
        """Backward and optimiser step (fp16: scaled, a step with inf gradients skipped)."""
        optimizer.zero_grad(set_to_none=True)
        self.scaler.scale(loss).backward()
        self.scaler.step(optimizer)
        self.scaler.update()
