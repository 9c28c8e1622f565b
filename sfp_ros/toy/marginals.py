"""Sample trajectories from a learned field and compare per-time marginals with the demos."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from sfp_ros.core.integrator import IntegratorConfig, StreamingIntegrator
from sfp_ros.core.loss import ConditionalFlow, VelocityFn


def sample_trajectories(
    velocity: VelocityFn, flow: ConditionalFlow, x0: Tensor, t_pred: int, substeps: int = 4
) -> Tensor:
    """Integrate from flow states x0 (N, S) over t in [0, 1] -> actions (N, T_pred + 1, D).

    The caller chooses x0, so this covers both training-time noise (x0 ~ p_xi^0) and the
    deterministic test-time start.
    """
    integrator = StreamingIntegrator(
        flow, velocity, IntegratorConfig(t_pred=t_pred, t_chunk=t_pred, substeps=substeps)
    )
    integrator.start_from_state(x0, torch.zeros(x0.shape[0], 0))
    actions = [flow.action(x0), *integrator.remaining_actions()]
    return torch.stack(actions, dim=1)


@dataclass(frozen=True)
class MarginalStats:
    """Per-mode statistics of 1-D samples at one time index.

    Attributes:
        weights: (M,) fraction of samples nearest to each demo.
        means: (M,) mean of the samples assigned to each demo.
        stds: (M,) std of the samples assigned to each demo.
    """

    weights: Tensor
    means: Tensor
    stds: Tensor


def marginal_stats(samples: Tensor, demos: Tensor, index: int) -> MarginalStats:
    """Assign each sample at knot ``index`` to its nearest demo; samples (N, T+1, 1)."""
    values = samples[:, index, 0]
    centres = demos[:, index, 0].to(values.dtype)
    nearest = (values[:, None] - centres[None, :]).abs().argmin(dim=1)
    weights, means, stds = [], [], []
    for mode in range(len(centres)):
        chosen = values[nearest == mode]
        weights.append(chosen.numel() / values.numel())
        means.append(chosen.mean().item() if chosen.numel() else float("nan"))
        stds.append(chosen.std().item() if chosen.numel() > 1 else float("nan"))
    return MarginalStats(torch.tensor(weights), torch.tensor(means), torch.tensor(stds))
