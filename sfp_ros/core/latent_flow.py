"""Latent-variable conditional flow over (a, z) (paper appendix "Decoupling stochasticity")."""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from sfp_ros.core.conditional_flow import FlowSample
from sfp_ros.core.trajectory import PiecewiseLinearTrajectory


@dataclass(frozen=True)
class LatentFlowConfig:
    """sigma0 / sigma1: initial / final std of a; k: stabilizing gain.

    Requires sigma1 >= sigma0 exp(-k) so that the residual std sigma_r is real.
    """

    sigma0: float = 0.01
    sigma1: float = 0.1
    k: float = 10.0

    def __post_init__(self) -> None:
        for name in ("sigma0", "sigma1", "k"):
            value = getattr(self, name)
            if not (value >= 0.0 and math.isfinite(value)):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if self.sigma1 > 1.0:
            raise ValueError(f"sigma1 must be <= 1 (z shrinks from N(0, 1)), got {self.sigma1}")
        if self.sigma1 < self.sigma0 * math.exp(-self.k):
            raise ValueError("sigma1 must be >= sigma0 * exp(-k)")

    @property
    def sigma_r(self) -> float:
        """Residual std sqrt(sigma1^2 - sigma0^2 exp(-2k))."""
        return math.sqrt(self.sigma1**2 - self.sigma0**2 * math.exp(-2.0 * self.k))


class LatentConditionalFlow:
    """Flow in the extended state x = [a, z] with z_0 ~ N(0, I).

    a(t) = xi(t) + (a_0 - xi(0)) e^{-kt} + sigma_r t z_0
    z(t) = (1 - (1 - sigma1) t) z_0 + t xi(t)
    The sign of z_0 picks the mode, so a can start deterministically at the last action.
    """

    def __init__(self, config: LatentFlowConfig) -> None:
        self.config = config

    def state_dim(self, action_dim: int) -> int:
        return 2 * action_dim

    def _shrink(self, t: Tensor) -> Tensor:
        return 1.0 - (1.0 - self.config.sigma1) * t

    def action_std(self, t: Tensor) -> Tensor:
        """Marginal std of a: sqrt(sigma0^2 e^{-2kt} + sigma_r^2 t^2), (B,) -> (B,)."""
        c = self.config
        return torch.sqrt(c.sigma0**2 * torch.exp(-2.0 * c.k * t) + (c.sigma_r * t) ** 2)

    def velocity(self, xi: PiecewiseLinearTrajectory, x: Tensor, t: Tensor) -> Tensor:
        """Conditional velocity [v^a, v^z] at x = [a, z] (B, 2D), t (B,) -> (B, 2D)."""
        c = self.config
        a, z = x.chunk(2, dim=-1)
        pos, vel = xi.position(t), xi.velocity(t)
        tt = t.unsqueeze(-1).to(x.dtype)
        z_residual = (z - tt * pos) / self._shrink(tt)
        v_a = vel - c.k * (a - pos) + c.sigma_r * (1.0 + c.k * tt) * z_residual
        v_z = pos + tt * vel - (1.0 - c.sigma1) * z_residual
        return torch.cat([v_a, v_z], dim=-1)

    def sample(
        self, xi: PiecewiseLinearTrajectory, t: Tensor, generator: torch.Generator | None = None
    ) -> FlowSample:
        """Push (a_0, z_0) through the flow diffeomorphism to time t."""
        c = self.config
        pos0 = xi.knots[:, 0]
        noise = torch.randn((2,) + pos0.shape, generator=generator, device=pos0.device,
                            dtype=pos0.dtype)
        a0, z0 = pos0 + c.sigma0 * noise[0], noise[1]
        tt = t.unsqueeze(-1).to(pos0.dtype)
        pos = xi.position(t)
        a = pos + (a0 - pos0) * torch.exp(-c.k * tt) + c.sigma_r * tt * z0
        z = self._shrink(tt) * z0 + tt * pos
        x = torch.cat([a, z], dim=-1)
        return FlowSample(t=t, x=x, target=self.velocity(xi, x, t))

    def initial_state(
        self, a_start: Tensor, sigma0: float = 0.0, generator: torch.Generator | None = None
    ) -> Tensor:
        """[a_0, z_0] with a_0 = a_start (+ sigma0 noise) and z_0 ~ N(0, I)."""
        noise = torch.randn((2,) + a_start.shape, generator=generator, device=a_start.device,
                            dtype=a_start.dtype)
        return torch.cat([a_start + sigma0 * noise[0], noise[1]], dim=-1)

    def action(self, x: Tensor) -> Tensor:
        """The action half a of x = [a, z]."""
        return x[..., : x.shape[-1] // 2]
