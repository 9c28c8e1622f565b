"""The one policy interface every method implements (training and execution).

Training: ``forward(batch)`` returns the loss, so DistributedDataParallel can wrap the policy.
Execution, driven by a control loop one tick at a time:
  begin_chunk(obs_state, image, start)   encode the newest observation (and, for chunk
                                         methods, generate the whole chunk)
  next_action()                          the next setpoint; SFP integrates one Delta t here
  chunk_done                             True when a new observation must be taken
Time to first action is therefore begin_chunk + one next_action for every method.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Callable

import numpy as np
import torch
from torch import Tensor, nn

from sfp_ros.core.horizons import T_CHUNK, T_PRED
from sfp_ros.core.normalizer import MinMaxNormalizer
from sfp_ros.core.spline import MAX_EULER_SUBSTEPS
from sfp_ros.policy.encoders import EncoderConfig, ObservationEncoder

if TYPE_CHECKING:  # training only: a node loads no dataset code (nor the recorder's mcap)
    from sfp_ros.policy.dataset import Batch

METHODS = ("sfp", "diffusion", "flow_chunk", "regression")


def setpoint_row(action: Tensor) -> np.ndarray:
    """A policy's (B, D) output as the float64 setpoint (D,) of its first row, which the
    safety filter takes (widened in numpy: half the cost of three tensor ops)."""
    return action.cpu().numpy()[0].astype(np.float64)


@dataclass(frozen=True)
class PolicyConfig:
    """Attributes:
        method: one of METHODS.
        action_dim: D (the arm's joints + gripper).
        encoder: observation encoder (shared by all methods).
        t_pred / t_chunk: prediction horizon and actions executed per observation.
        hidden_dim / num_blocks: width and depth of the FiLM MLP head (same for all methods).
        params: method-specific hyperparameters (validated by the method).
    """

    method: str
    action_dim: int
    encoder: EncoderConfig
    t_pred: int = T_PRED
    t_chunk: int = T_CHUNK
    hidden_dim: int = 256
    num_blocks: int = 3
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if not 1 <= self.t_chunk <= self.t_pred:
            raise ValueError(f"need 1 <= t_chunk <= t_pred, got {self.t_chunk}, {self.t_pred}")
        if self.action_dim < 1:
            raise ValueError("action_dim must be >= 1")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "PolicyConfig":
        data = dict(data)
        data["encoder"] = EncoderConfig(**data["encoder"])
        return cls(**data)


class Policy(nn.Module):
    """Observation encoder + method head; normalisers are part of the policy, never separate."""

    def __init__(self, config: PolicyConfig, obs_normalizer: MinMaxNormalizer,
                 action_normalizer: MinMaxNormalizer) -> None:
        super().__init__()
        if obs_normalizer.dim != config.encoder.obs_dim:
            raise ValueError(f"obs normaliser has {obs_normalizer.dim} dims, "
                             f"encoder expects {config.encoder.obs_dim}")
        if action_normalizer.dim != config.action_dim:
            raise ValueError(f"action normaliser has {action_normalizer.dim} dims, "
                             f"policy has {config.action_dim}")
        self.config = config
        self.obs_normalizer = obs_normalizer
        self.action_normalizer = action_normalizer
        self.encoder = ObservationEncoder(config.encoder)
        self.generator: torch.Generator | None = None

    @property
    def cond_dim(self) -> int:
        return self.config.encoder.cond_dim

    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    def reset(self, seed: int) -> None:
        """New episode: drop any unfinished chunk, seed execution noise (z, diffusion)."""
        self.generator = torch.Generator(self.device).manual_seed(seed)
        self.clear_chunk()

    def clear_chunk(self) -> None:
        raise NotImplementedError

    def encode(self, obs_state: Tensor, image: Tensor | None) -> Tensor:
        return self.encoder(self.obs_normalizer.normalize(obs_state), image)

    def forward(self, batch: Batch) -> tuple[Tensor, dict[str, Tensor]]:
        """(training loss, its parts detached for logging: "policy") for a batch (raw units
        in, normalised inside)."""
        cond = self.encode(batch.obs_state, batch.image)
        loss = self.loss(cond, self.action_normalizer.normalize(batch.trajectory))
        return loss, {"policy": loss.detach()}

    def loss(self, cond: Tensor, trajectory: Tensor) -> Tensor:
        """cond (B, C), normalised trajectory (B, T_pred + 1, D) -> scalar loss."""
        raise NotImplementedError

    @torch.no_grad()
    def begin_chunk(self, obs_state: Tensor, image: Tensor | None, start: Tensor) -> None:
        """obs_state (B, H, S), image (B, H, 3, h, w) or None, start (B, D) raw."""
        self.begin_planned(self.plan(obs_state, image), start)

    @torch.no_grad()
    def plan(self, obs_state: Tensor, image: Tensor | None) -> Any:
        """Everything a chunk start needs from the observation (here its encoding); changes
        no execution state, so it can run ahead of the chunk boundary on another thread."""
        return self.encode(obs_state, image)

    @torch.no_grad()
    def begin_planned(self, plan: Any, start: Tensor) -> None:
        """begin_chunk with plan(obs_state, image) computed beforehand."""
        raise NotImplementedError

    @torch.no_grad()
    def next_action(self) -> Tensor:
        """The next setpoint (B, D) in raw units."""
        return self.action_normalizer.unnormalize(self.step())

    def next_setpoint(self) -> np.ndarray:
        """next_action()'s first row as setpoint_row gives it: what a control loop
        publishes each tick."""
        return setpoint_row(self.next_action())

    def step(self) -> Tensor:
        raise NotImplementedError

    defer_steps = False  # True: the control loop calls prefetch() between its ticks
    lead = 0  # actions of its horizon a chunk spends before its first command (SFP's lead)
    # whether a chunk may begin some ticks after its boundary, while the finished one goes on
    # (late_plan): a chunk method's plan is a timed trajectory that would then run late
    late_start = False

    def prefetch(self) -> bool:
        """Work the next ticks would do that can run now, between ticks (SFP with
        defer_steps: the Euler step its spline needs next); whether there was any. A loop
        that calls it after publishing takes that forward out of its ticks."""
        return False

    @property
    def chunk_done(self) -> bool:
        raise NotImplementedError

    @torch.no_grad()
    def continuation(self) -> Callable[[], Tensor] | None:
        """The chunk just finished, continued past its end (its horizon is t_pred, it
        executes t_chunk): a function giving its next setpoint (B, D, raw) each call, for
        (t_pred - t_chunk) * substeps calls, while the next chunk runs; None when no chunk
        has finished. For a velocity-continuous hand-over between chunks."""
        tail = self.tail()
        if tail is None:
            return None
        return lambda: self.action_normalizer.unnormalize(tail())

    def continuation_setpoints(self) -> Callable[[], np.ndarray] | None:
        """continuation() as next_setpoint() gives its calls."""
        tail = self.continuation()
        return None if tail is None else (lambda: setpoint_row(tail()))

    def tail(self) -> Callable[[], Tensor] | None:
        """continuation in normalised units."""
        raise NotImplementedError

    def forwards_per_chunk(self) -> int:
        """Head forwards spent per chunk (for latency reports)."""
        raise NotImplementedError

    def set_substeps(self, substeps: int, euler_steps: int = MAX_EULER_SUBSTEPS) -> None:
        """Control ticks per demo action, for a control loop faster than the demo rate;
        euler_steps: a flow's Euler steps per demo action at most (ControlConfig's)."""
        raise NotImplementedError


class ChunkPolicy(Policy):
    """Methods that generate all T_pred actions at once and execute the first t_chunk.

    Generating the chunk is the plan (so a control loop can run it ahead of the chunk
    boundary, on another thread); a loop faster than the demo rate reaches each action
    linearly over its sub-steps, the usual way to run a chunked policy on a fast servo."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._chunk: Tensor | None = None  # (B, T_pred + 1, D) normalised, knot 0: start
        self._index = 0
        self.substeps = 1

    def set_substeps(self, substeps: int, euler_steps: int = MAX_EULER_SUBSTEPS) -> None:
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        self.substeps = substeps

    def clear_chunk(self) -> None:
        self._chunk, self._index = None, 0

    @torch.no_grad()
    def plan(self, obs_state: Tensor, image: Tensor | None) -> Tensor:
        """The whole chunk (B, T_pred, D), normalised: every forward the method needs."""
        return self.generate(self.encode(obs_state, image))

    @torch.no_grad()
    def begin_planned(self, plan: Tensor, start: Tensor) -> None:
        start = self.action_normalizer.normalize(start)
        self._chunk = torch.cat([start.unsqueeze(1), plan], dim=1)
        self._index = 0

    def generate(self, cond: Tensor) -> Tensor:
        raise NotImplementedError

    def _at(self, chunk: Tensor, tick: int) -> Tensor:
        """Sub-step ``tick`` of a chunk: linear from the previous action to the next."""
        i, j = divmod(tick, self.substeps)
        before, after = chunk[:, i], chunk[:, i + 1]
        return before + (after - before) * ((j + 1) / self.substeps)

    def step(self) -> Tensor:
        if self._chunk is None or self.chunk_done:
            raise RuntimeError("begin_chunk() must be called before next_action()")
        action = self._at(self._chunk, self._index)
        self._index += 1
        return action

    @property
    def chunk_done(self) -> bool:
        return self._chunk is None or self._index >= self.config.t_chunk * self.substeps

    def tail(self) -> Callable[[], Tensor] | None:
        """The generated actions past the executed ones (free: they exist already)."""
        if self._chunk is None or not self.chunk_done:
            return None
        chunk, ticks = self._chunk, iter(range(self._index, self.config.t_pred * self.substeps))
        return lambda: self._at(chunk, next(ticks))

    def flat(self, trajectory: Tensor) -> Tensor:
        """Future knots (B, T_pred + 1, D) -> (B, T_pred * D), the chunk being modelled."""
        return trajectory[:, 1:].flatten(1)

    def unflat(self, x: Tensor) -> Tensor:
        return x.reshape(x.shape[0], self.config.t_pred, self.config.action_dim)
