"""Streaming Flow Policy head: v_theta(a, t | h) trained with Alg. 1, executed with Alg. 2.

params: sigma0 (0.4), k (10), latent (False), sigma1 (0.1, latent only), substeps (1), lead
(0: actions each chunk integrates before its first command, see IntegratorConfig.lead).
One next_action() = one Euler step = one network forward, up to 10 Euler steps per demo
action (100 Hz at a 10 Hz demo rate); a faster loop's ticks between Euler steps follow a
cubic B-spline over them (sfp_ros.core.spline).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterator

import numpy as np
import torch
from torch import Tensor

from sfp_ros.core.conditional_flow import StabilizingConditionalFlow, StabilizingFlowConfig
from sfp_ros.core.spline import MAX_EULER_SUBSTEPS, SplineStream, euler_substeps
from sfp_ros.core.integrator import IntegratorConfig, StreamingIntegrator
from sfp_ros.core.latent_flow import LatentConditionalFlow, LatentFlowConfig
from sfp_ros.core.loss import cfm_loss
from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig
from sfp_ros.core.trajectory import PiecewiseLinearTrajectory
from sfp_ros.policy.base import Policy

DEFAULTS = {"sigma0": 0.4, "k": 10.0, "latent": False, "sigma1": 0.1, "substeps": 1,
            "lead": 0}


@dataclass
class _Ticks:
    """Ticks left of the chunk's stream: a plain object, as setting an nn.Module's
    attribute costs ~10 us, a twentieth of a 1 kHz tick."""

    left: int = 0


class StreamingFlowPolicy(Policy):
    late_start = True  # a chunk starts where the stream is (measured state or last command)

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
        self.lead = int(p["lead"])
        self.set_substeps(p["substeps"])

    def set_substeps(self, substeps: int, euler_steps: int = MAX_EULER_SUBSTEPS) -> None:
        """Control ticks per demo action, for a loop faster than the demo rate: Euler
        sub-steps, up to euler_steps, the ticks between them interpolated (the flow is
        prepared for the whole horizon, so a chunk can be continued)."""
        c = self.config
        euler = euler_substeps(substeps, euler_steps)
        self.ticks_per_step = substeps // euler
        self.integrator = StreamingIntegrator(
            self.flow, self.net,
            IntegratorConfig(t_pred=c.t_pred, t_chunk=c.t_chunk, substeps=euler,
                             overlap=c.t_pred - c.t_chunk - self.lead, lead=self.lead),
            prepare=self.net.prepare_chunk)
        self._stream: SplineStream | None = None
        self._faded: SplineStream | None = None  # the finished chunk's (its continuation)
        self._ticks = _Ticks()
        self._chunks = 0

    def _horizon(self) -> Iterator[Tensor]:
        """The chunk's Euler steps, then its continuation's: one spline over the horizon,
        so the stream a crossfade fades from goes on through the chunk's end unbroken."""
        integrator = self.integrator
        for _ in range(integrator.config.steps_per_chunk):
            yield integrator.step()
        tail = integrator.continuation()
        if tail is not None:
            while not tail.chunk_done:
                yield tail.step()

    def loss(self, cond: Tensor, trajectory: Tensor) -> Tensor:
        return cfm_loss(self.net, self.flow, PiecewiseLinearTrajectory(trajectory), cond)

    def clear_chunk(self) -> None:
        self.integrator.reset()
        self._stream, self._faded, self._ticks.left = None, None, 0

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
        if self.ticks_per_step > 1:
            c, euler, ticks = self.config, self.integrator.config.substeps, self.ticks_per_step
            steps = self._horizon()
            self._chunks += 1
            self._faded = self._stream if self.chunk_done else None
            self._stream = SplineStream(
                lambda: next(steps), self.flow.action(self.integrator.state()), ticks,
                (c.t_chunk + self.integrator.config.overlap) * euler,
                phase=0 if self._chunks % 2 else ticks // 2,  # apart from the faded one
                deferred=self.defer_steps, rows=self._setpoints)
            self._ticks.left = c.t_chunk * euler * ticks

    def _setpoints(self, values: Tensor) -> np.ndarray:
        """A spline segment's ticks (ticks, B, D) as their setpoints (ticks, D): in raw
        units, float64, once a segment (four tensor ops a tick otherwise)."""
        return self.action_normalizer.unnormalize(values[:, 0]).cpu().numpy().astype(np.float64)

    def _spline_tick(self) -> SplineStream:
        if self._ticks.left <= 0:
            raise RuntimeError("chunk finished; call begin_chunk() with a new observation")
        self._ticks.left -= 1
        return self._stream

    def step(self) -> Tensor:
        if self._stream is None:
            return self.integrator.step()
        return self._spline_tick()()

    def next_setpoint(self) -> np.ndarray:
        if self._stream is None:
            return super().next_setpoint()
        return self._spline_tick().row()

    def prefetch(self) -> bool:
        return any(s is not None and s.prefetch() for s in (self._stream, self._faded))

    @property
    def chunk_done(self) -> bool:
        if self._stream is None:
            return self.integrator.chunk_done
        return self._ticks.left <= 0

    def continuation_setpoints(self) -> Callable[[], np.ndarray] | None:
        if self.ticks_per_step == 1:
            return super().continuation_setpoints()
        return self._stream.row if self._stream is not None and self.chunk_done else None

    def tail(self) -> Callable[[], Tensor] | None:
        """The finished chunk's flow integrated on (an Euler step, one forward, every
        ticks_per_step calls; the calls between interpolated)."""
        if self.ticks_per_step == 1:
            tail = self.integrator.continuation()
            return None if tail is None else tail.step
        return self._stream if self._stream is not None and self.chunk_done else None

    def forwards_per_chunk(self) -> int:
        c = self.integrator.config
        return c.lead_steps + c.steps_per_chunk
