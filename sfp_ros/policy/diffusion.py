"""Diffusion Policy baseline over the whole chunk, with diffusers' DDPM and DDIM schedulers.

params: num_train_timesteps (100), sampler ("ddpm" | "ddim"), inference_steps (100 for
DDPM, 10 for DDIM by default). One trained model serves both samplers, as in Diffusion Policy.
"""
from __future__ import annotations

from typing import Any

import torch
from diffusers import DDIMScheduler, DDPMScheduler
from torch import Tensor
from torch.nn import functional as F

from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig
from sfp_ros.policy.base import ChunkPolicy

DEFAULTS = {"num_train_timesteps": 100, "sampler": "ddpm", "inference_steps": None}
SAMPLERS = {"ddpm": (DDPMScheduler, 100), "ddim": (DDIMScheduler, 10)}


class DiffusionPolicy(ChunkPolicy):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        unknown = set(self.config.params) - set(DEFAULTS)
        if unknown:
            raise ValueError(f"unknown diffusion parameters {sorted(unknown)}")
        p = {**DEFAULTS, **self.config.params}
        if p["sampler"] not in SAMPLERS:
            raise ValueError(f"sampler must be one of {sorted(SAMPLERS)}, got {p['sampler']!r}")
        self.train_scheduler = DDPMScheduler(
            num_train_timesteps=p["num_train_timesteps"], beta_schedule="squaredcos_cap_v2",
            clip_sample=True, prediction_type="epsilon")
        scheduler_cls, default_steps = SAMPLERS[p["sampler"]]
        self.sampler = scheduler_cls.from_config(self.train_scheduler.config)
        self.inference_steps = p["inference_steps"] or default_steps
        c = self.config
        self.net = VelocityMLP(VelocityNetConfig(
            state_dim=c.t_pred * c.action_dim, cond_dim=self.cond_dim,
            hidden_dim=c.hidden_dim, num_blocks=c.num_blocks))

    def _time(self, timesteps: Tensor) -> Tensor:
        return timesteps.float() / self.train_scheduler.config.num_train_timesteps

    def loss(self, cond: Tensor, trajectory: Tensor) -> Tensor:
        x0 = self.flat(trajectory)
        noise = torch.randn_like(x0)
        steps = torch.randint(0, self.train_scheduler.config.num_train_timesteps,
                              (x0.shape[0],), device=x0.device)
        noisy = self.train_scheduler.add_noise(x0, noise, steps)
        return F.mse_loss(self.net(noisy, self._time(steps), cond), noise)

    def generate(self, cond: Tensor) -> Tensor:
        c = self.config
        x = torch.randn((cond.shape[0], c.t_pred * c.action_dim), generator=self.generator,
                        device=cond.device, dtype=cond.dtype)
        self.sampler.set_timesteps(self.inference_steps, device=cond.device)
        for t in self.sampler.timesteps:
            steps = torch.full((x.shape[0],), int(t), device=x.device)
            eps = self.net(x, self._time(steps), cond)
            x = self.sampler.step(eps, t, x, generator=self.generator).prev_sample
        return self.unflat(x)

    def forwards_per_chunk(self) -> int:
        return self.inference_steps
