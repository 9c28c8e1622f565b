"""1-D demonstration sets from the paper's toy figures, as (N, T_pred + 1, 1) knot tensors."""
from __future__ import annotations

import math

import torch
from torch import Tensor


def _grid(t_pred: int) -> Tensor:
    return torch.linspace(0.0, 1.0, t_pred + 1, dtype=torch.float64)


def two_mode_demos(t_pred: int = 16, amplitude: float = 0.8) -> Tensor:
    """Two demos from a = 0 that diverge left and right (paper Fig. 2)."""
    shape = amplitude * torch.sin(0.5 * math.pi * _grid(t_pred))
    return torch.stack([-shape, shape]).unsqueeze(-1)


def s_shaped_demos(t_pred: int = 16, amplitude: float = 0.8) -> Tensor:
    """Two demos that swap sides and intersect at t = 0.5 (paper limitations figure)."""
    shape = amplitude * torch.cos(math.pi * _grid(t_pred))
    return torch.stack([-shape, shape]).unsqueeze(-1)
