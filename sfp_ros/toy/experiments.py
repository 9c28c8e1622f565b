"""The four toy experiments shared by the demo figure and the tests.

Parameters are the reference ones (sigma0 = 0.4, k = 10) except where a toy needs wider tubes:
the intersecting S demos use k = 2 so that the tube at the crossing (t = 0.5) stays wide enough
for a small MLP to resolve, and the latent variant uses sigma0 = 0.1, sigma1 = 0.3, k = 2
(with sigma0 -> 0 the mode decision happens at t ~ 0 on a scale Euler steps cannot resolve).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch
from torch import Tensor

from sfp_ros.core.conditional_flow import StabilizingConditionalFlow, StabilizingFlowConfig
from sfp_ros.core.latent_flow import LatentConditionalFlow, LatentFlowConfig
from sfp_ros.core.loss import ConditionalFlow
from sfp_ros.core.networks import VelocityMLP
from sfp_ros.toy.demos import s_shaped_demos, two_mode_demos
from sfp_ros.toy.marginals import sample_trajectories
from sfp_ros.toy.fit import ToyTrainConfig, train_toy

T_PRED = 16
SUBSTEPS = 16


@dataclass(frozen=True)
class ToyExperiment:
    """A demo set, a conditional flow, and how its samples start.

    Attributes:
        deterministic_start: start every sample at xi(0) (latent variant, sigma0 = 0 at test)
            instead of drawing a_0 from the training-time p_xi^0.
    """

    name: str
    demos: Callable[[], Tensor]
    flow: ConditionalFlow
    deterministic_start: bool = False


EXPERIMENTS = {
    "two_mode": ToyExperiment("two_mode", two_mode_demos,
                              StabilizingConditionalFlow(StabilizingFlowConfig(0.4, 10.0))),
    "two_mode_k0": ToyExperiment("two_mode_k0", two_mode_demos,
                                 StabilizingConditionalFlow(StabilizingFlowConfig(0.4, 0.0))),
    "s_shaped": ToyExperiment("s_shaped", s_shaped_demos,
                              StabilizingConditionalFlow(StabilizingFlowConfig(0.4, 2.0))),
    "latent": ToyExperiment("latent", two_mode_demos,
                            LatentConditionalFlow(LatentFlowConfig(0.1, 0.3, 2.0)), True),
}


@dataclass(frozen=True)
class ToyResult:
    """Attributes:
        demos: (M, T+1, 1) demonstrations.
        samples: (N, T+1, 1) trajectories integrated from the learned field.
        net: the trained velocity network.
    """

    experiment: ToyExperiment
    demos: Tensor
    samples: Tensor
    net: VelocityMLP


def initial_states(experiment: ToyExperiment, demos: Tensor, n: int,
                   generator: torch.Generator) -> Tensor:
    """Flow states at t = 0 for n samples."""
    flow = experiment.flow
    if experiment.deterministic_start:
        return flow.initial_state(demos[:1, 0].float().expand(n, -1), 0.0, generator)
    index = torch.randint(len(demos), (n,), generator=generator)
    return flow.initial_state(demos[index, 0].float(), flow.config.sigma0, generator)


def run_experiment(name: str, n_samples: int = 4000, seed: int = 0,
                   train: ToyTrainConfig | None = None, progress: bool = True) -> ToyResult:
    """Train on the demos, then integrate n_samples trajectories over t in [0, 1]."""
    experiment = EXPERIMENTS[name]
    demos = experiment.demos()
    net = train_toy(demos, experiment.flow, train or ToyTrainConfig(seed=seed), progress)
    generator = torch.Generator().manual_seed(seed + 1)
    x0 = initial_states(experiment, demos, n_samples, generator)
    samples = sample_trajectories(net, experiment.flow, x0, T_PRED, SUBSTEPS)
    return ToyResult(experiment, demos, samples, net)
