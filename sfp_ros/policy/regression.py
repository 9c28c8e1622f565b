"""Regression baseline: one forward predicts the chunk, trained with MSE (averages modes)."""
from __future__ import annotations

from typing import Any

from torch import Tensor, nn
from torch.nn import functional as F

from sfp_ros.policy.base import ChunkPolicy


class RegressionPolicy(ChunkPolicy):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if self.config.params:
            raise ValueError(f"regression takes no parameters, got {sorted(self.config.params)}")
        c = self.config
        layers: list[nn.Module] = [nn.Linear(self.cond_dim, c.hidden_dim)]
        for _ in range(c.num_blocks):
            layers += [nn.Mish(), nn.Linear(c.hidden_dim, c.hidden_dim)]
        layers += [nn.Mish(), nn.Linear(c.hidden_dim, c.t_pred * c.action_dim)]
        self.net = nn.Sequential(*layers)

    def loss(self, cond: Tensor, trajectory: Tensor) -> Tensor:
        return F.mse_loss(self.net(cond), self.flat(trajectory))

    def generate(self, cond: Tensor) -> Tensor:
        return self.unflat(self.net(cond))

    def forwards_per_chunk(self) -> int:
        return 1
