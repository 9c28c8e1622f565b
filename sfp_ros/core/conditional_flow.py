"""Stabilizing conditional flow around one demonstration (paper Sec. 3, Theorem 1)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from sfp_ros.core.trajectory import PiecewiseLinearTrajectory


@dataclass(frozen=True)
class FlowSample:
    """A training sample of a conditional flow.

    Attributes:
        t: (B,) flow times.
        x: (B, S) flow states (S = D for SFP, 2D for the latent variant).
        target: (B, S) conditional velocity v_xi(x, t), the regression target.
    """

    t: Tensor
    x: Tensor
    target: Tensor


@dataclass(frozen=True)
class StabilizingFlowConfig:
    """sigma0: initial std of a around xi(0); k: stabilizing gain (0 disables stabilization)."""

    sigma0: float = 0.4
    k: float = 10.0

    def __post_init__(self) -> None:
        if not (self.sigma0 >= 0.0 and math.isfinite(self.sigma0)):
            raise ValueError(f"sigma0 must be finite and >= 0, got {self.sigma0}")
        if not (self.k >= 0.0 and math.isfinite(self.k)):
            raise ValueError(f"k must be finite and >= 0, got {self.k}")


class StabilizingConditionalFlow:
    """v_xi(a, t) = xi_dot(t) - k (a - xi(t)), a_0 ~ N(xi(0), sigma0^2).

    Theorem 1: a_t ~ N(xi(t), sigma0^2 exp(-2 k t)), so training samples are drawn in closed
    form instead of by integration.
    """

    def __init__(self, config: StabilizingFlowConfig) -> None:
        self.config = config

    def state_dim(self, action_dim: int) -> int:
        return action_dim

    def std(self, t: Tensor) -> Tensor:
        """sigma_t = sigma0 exp(-k t), (B,) -> (B,)."""
        return self.config.sigma0 * torch.exp(-self.config.k * t)

    def velocity(self, xi: PiecewiseLinearTrajectory, x: Tensor, t: Tensor) -> Tensor:
        """Conditional velocity field v_xi(a, t): x (B, D), t (B,) -> (B, D)."""
        return xi.velocity(t) - self.config.k * (x - xi.position(t))

    def sample(
        self, xi: PiecewiseLinearTrajectory, t: Tensor, generator: torch.Generator | None = None
    ) -> FlowSample:
        """Draw a_t ~ N(xi(t), sigma_t^2) and its target velocity."""
        mean = xi.position(t)
        noise = torch.randn(mean.shape, generator=generator, device=mean.device, dtype=mean.dtype)
        x = mean + self.std(t).unsqueeze(-1).to(mean.dtype) * noise
        return FlowSample(t=t, x=x, target=self.velocity(xi, x, t))

    def initial_state(
        self, a_start: Tensor, sigma0: float = 0.0, generator: torch.Generator | None = None
    ) -> Tensor:
        """Flow state at t = 0 from a start action (B, D); sigma0 = 0 at test time."""
        if sigma0 == 0.0:
            return a_start.clone()
        noise = torch.randn(a_start.shape, generator=generator, device=a_start.device,
                            dtype=a_start.dtype)
        return a_start + sigma0 * noise

    def action(self, x: Tensor) -> Tensor:
        """The action part of a flow state (identity here)."""
        return x
