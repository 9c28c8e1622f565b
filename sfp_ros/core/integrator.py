"""Streaming fixed-step Euler integrator (paper Algorithm 2).

Each call to :meth:`StreamingIntegrator.step` does exactly one Euler sub-step, i.e. one
network forward, so a control loop can publish every action the moment it exists. There is
deliberately no adaptive solver: its cost per step is unbounded, which a real-time loop cannot
afford.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Iterator

import torch
from torch import Tensor

from sfp_ros.core.horizons import T_CHUNK, T_PRED
from sfp_ros.core.loss import ConditionalFlow, VelocityFn

ChunkStep = Callable[[Tensor, int], Tensor]  # (x (B, S), sub-step index k) -> velocity


@dataclass(frozen=True)
class IntegratorConfig:
    """Chunking of the rescaled horizon.

    Attributes:
        t_pred: prediction horizon in actions; the trajectory spans t in [0, 1].
        t_chunk: actions executed open loop per chunk; the chunk spans [0, t_chunk / t_pred].
        substeps: Euler sub-steps per action (dt = 1 / (t_pred * substeps)).
        sigma0: std of the initial noise at test time (0 gives deterministic execution).
        overlap: actions past the chunk's end its flow can be continued for (a hand-over
            into the next chunk, see continuation); at most t_pred - t_chunk - lead.
        lead: actions the stream runs ahead of the chunk's start: each chunk integrates
            this many actions before it emits its first, so every command is the flow's
            value one lead later (a servo that lags its target by that much, e.g.
            Push-T's PD-tracked pusher under state imitation, then tracks the flow).
    """

    t_pred: int = T_PRED
    t_chunk: int = T_CHUNK
    substeps: int = 1
    sigma0: float = 0.0
    overlap: int = 0
    lead: int = 0

    def __post_init__(self) -> None:
        if self.t_pred < 1:
            raise ValueError(f"t_pred must be >= 1, got {self.t_pred}")
        if not 1 <= self.t_chunk <= self.t_pred:
            raise ValueError(f"t_chunk must be in [1, t_pred={self.t_pred}], got {self.t_chunk}")
        if self.substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {self.substeps}")
        if self.sigma0 < 0.0:
            raise ValueError(f"sigma0 must be >= 0, got {self.sigma0}")
        if not 0 <= self.lead <= self.t_pred - self.t_chunk:
            raise ValueError(f"lead must be in [0, t_pred - t_chunk = "
                             f"{self.t_pred - self.t_chunk}], got {self.lead}")
        if not 0 <= self.overlap <= self.t_pred - self.t_chunk - self.lead:
            raise ValueError(f"overlap must be in [0, t_pred - t_chunk - lead = "
                             f"{self.t_pred - self.t_chunk - self.lead}], got {self.overlap}")

    @property
    def steps_per_chunk(self) -> int:
        """Euler steps a chunk emits (after its lead)."""
        return self.t_chunk * self.substeps

    @property
    def lead_steps(self) -> int:
        return self.lead * self.substeps

    @property
    def dt(self) -> float:
        return 1.0 / (self.t_pred * self.substeps)


class StreamingIntegrator:
    """Integrates a <- a + v_theta(a, t | h_chunk) dt with the conditioning fixed per chunk."""

    def __init__(self, flow: ConditionalFlow, velocity: VelocityFn, config: IntegratorConfig,
                 prepare: Callable[[Tensor, Tensor, torch.dtype], ChunkStep] | None = None):
        """prepare(times (K,), cond, dtype) -> step(x, k), optional: the velocity with
        everything that is fixed over a chunk (conditioning, flow times) precomputed, so each
        sub-step runs only what depends on x (see VelocityMLP.prepare_chunk)."""
        self.flow = flow
        self.velocity = velocity
        self.config = config
        self.prepare = prepare
        self._chunk_step: ChunkStep | None = None
        self._times: Tensor | None = None  # the chunk's flow times, the same every chunk
        self._x: Tensor | None = None
        self._cond: Tensor | None = None
        self._step = 0

    @property
    def t(self) -> float:
        """Current flow time in [0, (lead + t_chunk) / t_pred]."""
        return self._step / (self.config.t_pred * self.config.substeps)

    @property
    def chunk_done(self) -> bool:
        c = self.config
        return self._x is None or self._step >= c.lead_steps + c.steps_per_chunk

    def reset(self) -> None:
        """Forget the current chunk (new episode): the next step needs start_chunk()."""
        self._x, self._cond, self._step, self._chunk_step = None, None, 0, None

    def start_chunk(
        self, a_start: Tensor, cond: Tensor, generator: torch.Generator | None = None,
        planned: ChunkStep | None = None
    ) -> None:
        """Begin a chunk from the measured state or last command (B, D), conditioning (B, C)
        (planned: plan(cond), computed ahead)."""
        if not torch.isfinite(a_start).all():
            raise ValueError("start action contains non-finite values")
        x0 = self.flow.initial_state(a_start, self.config.sigma0, generator)
        self.start_from_state(x0, cond, planned)

    def start_from_state(self, x0: Tensor, cond: Tensor, planned: ChunkStep | None = None
                         ) -> None:
        """Begin a chunk from a full flow state (B, S), e.g. a sampled [a_0, z_0]; its lead
        steps run here."""
        self._x = x0.clone()
        self._cond = cond
        self._step = 0
        self._chunk_step = planned if planned is not None else self.plan(cond)
        for _ in range(self.config.lead_steps):
            self._euler()

    def plan(self, cond: Tensor) -> ChunkStep | None:
        """The chunk's prepared step for conditioning cond (None without prepare); touches
        no integrator state but a cache, so it can run ahead of the chunk on another
        thread."""
        if self.prepare is None:
            return None
        c = self.config
        times = self._times
        if times is None or times.dtype != cond.dtype or times.device != cond.device:
            times = torch.tensor([k / (c.t_pred * c.substeps)  # as self.t, exactly
                                  for k in range((c.lead + c.t_chunk + c.overlap)
                                                 * c.substeps)],
                                 dtype=cond.dtype, device=cond.device)
            self._times = times
        return self.prepare(times, cond, cond.dtype)

    @torch.no_grad()
    def step(self) -> Tensor:
        """One Euler sub-step; returns the action (B, D) at the new flow time."""
        if self._x is None:
            raise RuntimeError("start_chunk() must be called before step()")
        if self.chunk_done:
            raise RuntimeError("chunk finished; call start_chunk() with a new observation")
        self._euler()
        return self.flow.action(self._x)

    def _euler(self) -> None:
        x = self._x
        if self._chunk_step is not None:
            velocity = self._chunk_step(x, self._step)
        else:
            t = torch.full((x.shape[0],), self.t, device=x.device, dtype=x.dtype)
            velocity = self.velocity(x, t, self._cond)
        self._x = x + velocity * self.config.dt
        self._step += 1

    def stream(
        self, a_start: Tensor, cond: Tensor, generator: torch.Generator | None = None
    ) -> Iterator[Tensor]:
        """Yield the chunk's t_chunk actions, each as soon as its sub-steps are done."""
        self.start_chunk(a_start, cond, generator)
        yield from self.remaining_actions()

    def remaining_actions(self) -> Iterator[Tensor]:
        """Yield the rest of the current chunk, one action per completed Delta t."""
        while not self.chunk_done:
            action = self.step()
            if self._step % self.config.substeps == 0:
                yield action

    def continuation(self) -> "StreamingIntegrator | None":
        """The finished chunk's flow, integrated on past the chunk's end for ``overlap``
        actions with the chunk's conditioning (None before a chunk finished); the next
        chunk may start here meanwhile."""
        c = self.config
        if self._x is None or not self.chunk_done or c.overlap == 0:
            return None
        tail = StreamingIntegrator(self.flow, self.velocity,
                                   replace(c, t_chunk=c.t_chunk + c.overlap, overlap=0))
        tail._x, tail._cond, tail._step = self._x, self._cond, self._step
        tail._chunk_step = self._chunk_step
        return tail

    def state(self) -> Tensor:
        """The full flow state (B, S) (includes z for the latent variant)."""
        if self._x is None:
            raise RuntimeError("no chunk started")
        return self._x
