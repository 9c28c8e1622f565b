"""Train an unconditional 1-D velocity field on a toy demo set (seconds on a CPU)."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor
from tqdm import tqdm

from sfp_ros.core.loss import ConditionalFlow, cfm_loss
from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig
from sfp_ros.core.trajectory import PiecewiseLinearTrajectory


@dataclass(frozen=True)
class ToyTrainConfig:
    steps: int = 2500
    batch_size: int = 256
    lr: float = 3e-3
    weight_decay: float = 1e-6
    hidden_dim: int = 128
    num_blocks: int = 3
    seed: int = 0


def train_toy(
    demos: Tensor, flow: ConditionalFlow, config: ToyTrainConfig, progress: bool = True
) -> VelocityMLP:
    """Algorithm 1 on demos (N, T_pred + 1, D), each demo drawn with equal probability."""
    torch.manual_seed(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    demos = demos.float()
    net = VelocityMLP(
        VelocityNetConfig(
            state_dim=flow.state_dim(demos.shape[-1]),
            hidden_dim=config.hidden_dim,
            num_blocks=config.num_blocks,
        )
    )
    optimizer = torch.optim.AdamW(net.parameters(), lr=config.lr,
                                  weight_decay=config.weight_decay)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=config.steps)
    cond = torch.zeros(config.batch_size, 0)
    bar = tqdm(range(config.steps), desc="toy training", disable=not progress, leave=False)
    for _ in bar:
        index = torch.randint(len(demos), (config.batch_size,), generator=generator)
        loss = cfm_loss(net, flow, PiecewiseLinearTrajectory(demos[index]), cond, generator)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        schedule.step()
        bar.set_postfix(loss=f"{loss.item():.4f}")
    return net.eval()
