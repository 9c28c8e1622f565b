"""Streaming Flow Policy head: v_theta(a, t | h) trained with Alg. 1, executed with Alg. 2.

params: sigma0 (0.4), k (10), latent (False), sigma1 (0.1, latent only), substeps (1).
One next_action() = one Euler step = one network forward.
"""
from __future__ import annotations

from typing import Any, Callable

import torch
from torch import Tensor

from sfp_ros.core.conditional_flow import StabilizingConditionalFlow, StabilizingFlowConfig
from sfp_ros.core.integrator import IntegratorConfig, StreamingIntegrator
from sfp_ros.core.latent_flow import LatentConditionalFlow, LatentFlowConfig
from sfp_ros.core.loss import cfm_loss
from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig
from sfp_ros.core.trajectory import PiecewiseLinearTrajectory
from sfp_ros.policy.base import Policy

DEFAULTS = {"sigma0": 0.4, "k": 10.0, "latent": False, "sigma1": 0.1, "substeps": 1}


class StreamingFlowPolicy(Policy):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        unknown = set(self.config.params) - set(DEFAULTS)
        if unknown:
            raise ValueError(f"unknown sfp parameters {sorted(unknown)}")
        p = {**DEFAULTS, **self.config.params}
        if p["latent"]:
            self.flow = LatentConditionalFlow(LatentFlowConfig(p["sigma0"], p["sigma1"], p["k"]))
        else:
            self.flow = StabilizingConditionalFlow(StabilizingFlowConfig(p["sigma0"], p["k"]))
        c = self.config
        self.net = VelocityMLP(VelocityNetConfig(
            state_dim=self.flow.state_dim(c.action_dim), cond_dim=self.cond_dim,
            hidden_dim=c.hidden_dim, num_blocks=c.num_blocks))
        self.set_substeps(p["substeps"])

    def set_substeps(self, substeps: int) -> None:
        """Euler sub-steps per demo action, for a control loop faster than the demo rate
        (the flow is prepared for the whole horizon, so a chunk can be continued)."""
        c = self.config
        self.integrator = StreamingIntegrator(
            self.flow, self.net,
            IntegratorConfig(t_pred=c.t_pred, t_chunk=c.t_chunk,
                             substeps=substeps, overlap=c.t_pred - c.t_chunk),
            prepare=self.net.prepare_chunk)

    def loss(self, cond: Tensor, trajectory: Tensor) -> Tensor:
        return cfm_loss(self.net, self.flow, PiecewiseLinearTrajectory(trajectory), cond)

    def clear_chunk(self) -> None:
        self.integrator.reset()

    @torch.no_grad()
    def plan(self, obs_state: Tensor, image: Tensor | None) -> tuple[Tensor, Any]:
        """The encoding and the chunk's prepared step (FiLM of the conditioning)."""
        cond = self.encode(obs_state, image)
        return cond, self.integrator.plan(cond)

    @torch.no_grad()
    def begin_planned(self, plan: tuple[Tensor, Any], start: Tensor) -> None:
        cond, step = plan
        self.integrator.start_chunk(self.action_normalizer.normalize(start), cond,
                                    self.generator, planned=step)

    def step(self) -> Tensor:
        return self.integrator.step()

    @property
    def chunk_done(self) -> bool:
        return self.integrator.chunk_done

    def tail(self) -> Callable[[], Tensor] | None:
        """The finished chunk's flow integrated on (one Euler sub-step, one forward, a call)."""
        tail = self.integrator.continuation()
        return None if tail is None else tail.step

    def forwards_per_chunk(self) -> int:
        return self.integrator.config.steps_per_chunk
