"""Flow-matching baseline over the whole chunk: linear path from N(0, I), Euler at test time.

params: inference_steps (10). Unlike SFP, nothing can be executed until all steps are done.
"""
from __future__ import annotations

from typing import Any

import torch
from torch import Tensor
from torch.nn import functional as F

from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig
from sfp_ros.policy.base import ChunkPolicy


class FlowChunkPolicy(ChunkPolicy):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        unknown = set(self.config.params) - {"inference_steps"}
        if unknown:
            raise ValueError(f"unknown flow_chunk parameters {sorted(unknown)}")
        self.inference_steps = int(self.config.params.get("inference_steps", 10))
        if self.inference_steps < 1:
            raise ValueError("inference_steps must be >= 1")
        c = self.config
        self.net = VelocityMLP(VelocityNetConfig(
            state_dim=c.t_pred * c.action_dim, cond_dim=self.cond_dim,
            hidden_dim=c.hidden_dim, num_blocks=c.num_blocks))

    def loss(self, cond: Tensor, trajectory: Tensor) -> Tensor:
        x1 = self.flat(trajectory)
        x0 = torch.randn_like(x1)
        t = torch.rand(x1.shape[0], device=x1.device)
        xt = x0 + t.unsqueeze(-1) * (x1 - x0)
        return F.mse_loss(self.net(xt, t, cond), x1 - x0)

    def generate(self, cond: Tensor) -> Tensor:
        c = self.config
        x = torch.randn((cond.shape[0], c.t_pred * c.action_dim), generator=self.generator,
                        device=cond.device, dtype=cond.dtype)
        dt = 1.0 / self.inference_steps
        for i in range(self.inference_steps):
            t = torch.full((x.shape[0],), i * dt, device=x.device, dtype=x.dtype)
            x = x + self.net(x, t, cond) * dt
        return self.unflat(x)

    def forwards_per_chunk(self) -> int:
        return self.inference_steps
