"""Velocity network v_theta(x, t | h): an MLP with sinusoidal time embedding and FiLM.

The paper keeps Diffusion Policy's conditional UNet but swaps its temporal convolutions for
linear layers, because SFP predicts one action (not a chunk) per call; this is that network.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from sfp_ros.core.state_path import NumpyStatePath


@dataclass(frozen=True)
class VelocityNetConfig:
    """Attributes:
        state_dim: flow-state size S (action dim, or twice it for the latent variant).
        cond_dim: observation-embedding size C (0 for unconditional toys).
        hidden_dim: width of the residual blocks.
        num_blocks: number of FiLM residual blocks.
        time_embed_dim: size of the sinusoidal time embedding (even).
    """

    state_dim: int
    cond_dim: int = 0
    hidden_dim: int = 256
    num_blocks: int = 3
    time_embed_dim: int = 64

    def __post_init__(self) -> None:
        if self.state_dim < 1 or self.hidden_dim < 1 or self.num_blocks < 1:
            raise ValueError(f"state_dim, hidden_dim and num_blocks must be >= 1: {self}")
        if self.cond_dim < 0:
            raise ValueError(f"cond_dim must be >= 0, got {self.cond_dim}")
        if self.time_embed_dim < 2 or self.time_embed_dim % 2:
            raise ValueError(f"time_embed_dim must be even and >= 2, got {self.time_embed_dim}")


class SinusoidalTimeEmbedding(nn.Module):
    """t in [0, 1] (B,) -> (B, E) sines and cosines at log-spaced frequencies 1..1000."""

    def __init__(self, dim: int, max_frequency: float = 1000.0) -> None:
        super().__init__()
        half = dim // 2
        freqs = torch.exp(torch.linspace(0.0, math.log(max_frequency), half))
        self.register_buffer("frequencies", freqs, persistent=False)

    def forward(self, t: Tensor) -> Tensor:
        angles = t.unsqueeze(-1) * self.frequencies.to(t.dtype)
        return torch.cat([angles.sin(), angles.cos()], dim=-1)


class FiLMResidualBlock(nn.Module):
    """h + W2 mish(FiLM_c(W1 mish(LN(h)))), FiLM_c(y) = y * (1 + gamma(c)) + beta(c)."""

    def __init__(self, hidden_dim: int, cond_dim: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(hidden_dim)
        self.fc1 = nn.Linear(hidden_dim, hidden_dim)
        self.fc2 = nn.Linear(hidden_dim, hidden_dim)
        self.film = nn.Linear(cond_dim, 2 * hidden_dim)
        self.act = nn.Mish()

    def forward(self, h: Tensor, c: Tensor) -> Tensor:
        return self.modulated(h, *self.modulation(c))

    def modulation(self, c: Tensor) -> tuple[Tensor, Tensor]:
        """(1 + gamma(c), beta(c)): fixed while c is (a chunk's conditioning and times)."""
        gamma, beta = self.film(c).chunk(2, dim=-1)
        return 1.0 + gamma, beta

    def modulated(self, h: Tensor, scale: Tensor, shift: Tensor) -> Tensor:
        y = self.fc1(self.act(self.norm(h)))
        return h + self.fc2(self.act(torch.addcmul(shift, y, scale)))


class VelocityMLP(nn.Module):
    """v_theta(x, t, cond): x (B, S), t (B,), cond (B, C) -> velocity (B, S)."""

    def __init__(self, config: VelocityNetConfig) -> None:
        super().__init__()
        self.config = config
        e = config.time_embed_dim
        self.time_embedding = nn.Sequential(
            SinusoidalTimeEmbedding(e), nn.Linear(e, 2 * e), nn.Mish(), nn.Linear(2 * e, e)
        )
        film_dim = e + config.cond_dim
        self.input = nn.Linear(config.state_dim, config.hidden_dim)
        self.blocks = nn.ModuleList(
            FiLMResidualBlock(config.hidden_dim, film_dim) for _ in range(config.num_blocks)
        )
        self.output = nn.Sequential(
            nn.LayerNorm(config.hidden_dim), nn.Mish(),
            nn.Linear(config.hidden_dim, config.state_dim),
        )
        self._exported: tuple[tuple, NumpyStatePath] | None = None
        self._parameters_list: list[nn.Parameter] | None = None

    def _film_input(self, t: Tensor, cond: Tensor | None, dtype: torch.dtype) -> Tensor:
        c = self.time_embedding(t.to(dtype))
        if self.config.cond_dim:
            if cond is None or cond.shape[-1] != self.config.cond_dim:
                got = None if cond is None else tuple(cond.shape)
                raise ValueError(f"expected cond (B, {self.config.cond_dim}), got {got}")
            c = torch.cat([c, cond.to(dtype)], dim=-1)
        return c

    def forward(self, x: Tensor, t: Tensor, cond: Tensor | None = None) -> Tensor:
        c = self._film_input(t, cond, x.dtype)
        h = self.input(x)
        for block in self.blocks:
            h = block(h, c)
        return self.output(h)

    @torch.no_grad()
    def prepare_chunk(self, times: Tensor, cond: Tensor | None, dtype: torch.dtype):
        """Streaming inference: a chunk visits known flow times (K,) with fixed cond (B, C),
        so the time embedding and every FiLM modulation are computed here once, in one
        batched pass; the returned step(x (B, S), k) -> velocity (B, S) then runs only the
        state path (the same arithmetic as forward at t = times[k]), in numpy on a CPU
        (sfp_ros.core.state_path: a third of torch's per-op cost at batch 1)."""
        if dtype == torch.float32 and self.input.weight.device.type == "cpu":
            return self._numpy_state_path().chunk(times, cond)
        batch = 1 if cond is None else cond.shape[0]
        t = times.to(dtype).repeat_interleave(batch)  # (K * B,)
        c = self._film_input(t, None if cond is None else cond.repeat(len(times), 1), dtype)
        films = [tuple(m.reshape(len(times), batch, -1) for m in block.modulation(c))
                 for block in self.blocks]

        def step(x: Tensor, k: int) -> Tensor:
            h = self.input(x)
            for block, (scale, shift) in zip(self.blocks, films):
                h = block.modulated(h, scale[k], shift[k])
            return self.output(h)
        return step

    def _numpy_state_path(self) -> NumpyStatePath:
        """The exported weights, re-exported whenever a parameter changed (training, loading:
        every in-place update bumps a tensor's version)."""
        if self._parameters_list is None:
            self._parameters_list = list(self.parameters())
        key = tuple((p.data_ptr(), p._version) for p in self._parameters_list)
        if self._exported is None or self._exported[0] != key:
            self._exported = (key, NumpyStatePath(self))
        return self._exported[1]
