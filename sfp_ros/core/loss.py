"""Conditional flow matching loss (paper Algorithm 1)."""
from __future__ import annotations

from typing import Callable, Protocol

import torch
from torch import Tensor

from sfp_ros.core.conditional_flow import FlowSample
from sfp_ros.core.trajectory import PiecewiseLinearTrajectory

VelocityFn = Callable[[Tensor, Tensor, Tensor], Tensor]
"""v_theta(x, t, cond): x (B, S), t (B,), cond (B, C) -> (B, S)."""


class ConditionalFlow(Protocol):
    """What the loss and integrator need of a conditional flow (SFP or latent SFP)."""

    def state_dim(self, action_dim: int) -> int: ...

    def sample(
        self, xi: PiecewiseLinearTrajectory, t: Tensor, generator: torch.Generator | None = None
    ) -> FlowSample: ...

    def initial_state(
        self, a_start: Tensor, sigma0: float = 0.0, generator: torch.Generator | None = None
    ) -> Tensor: ...

    def action(self, x: Tensor) -> Tensor: ...


def cfm_loss(
    velocity: VelocityFn,
    flow: ConditionalFlow,
    xi: PiecewiseLinearTrajectory,
    cond: Tensor,
    generator: torch.Generator | None = None,
) -> Tensor:
    """MSE between v_theta(x, t | h) and v_xi(x, t) at t ~ U[0, 1], x ~ p_xi(x | t).

    Args:
        velocity: the network v_theta.
        flow: conditional flow giving closed-form samples and targets.
        xi: (B, T_pred + 1, D) demonstration trajectories, normalised.
        cond: (B, C) conditioning (observation embedding) per trajectory.
    """
    knots = xi.knots
    t = torch.rand(knots.shape[0], generator=generator, device=knots.device, dtype=knots.dtype)
    sample = flow.sample(xi, t, generator=generator)
    prediction = velocity(sample.x, sample.t, cond)
    return torch.mean((prediction - sample.target) ** 2)
