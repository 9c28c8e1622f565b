"""Piecewise-linear demonstration trajectory xi(t) on the rescaled horizon t in [0, 1]."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass(frozen=True)
class PiecewiseLinearTrajectory:
    """A batch of trajectories through ``T_pred + 1`` equally spaced knots.

    The paper rescales the prediction horizon to [0, 1]; knot ``j`` sits at ``t = j / T_pred``.
    Piecewise-linear interpolation gives xi_dot exactly (constant per segment), which the
    stabilizing conditional flow needs as its trajectory velocity.

    Attributes:
        knots: (B, T_pred + 1, D) samples of the trajectory; D = action dimension.
    """

    knots: Tensor

    def __post_init__(self) -> None:
        if self.knots.ndim != 3 or self.knots.shape[1] < 2:
            raise ValueError(
                f"knots must have shape (B, T_pred + 1 >= 2, D), got {tuple(self.knots.shape)}"
            )

    @property
    def t_pred(self) -> int:
        return self.knots.shape[1] - 1

    def _segment(self, t: Tensor) -> tuple[Tensor, Tensor]:
        """Segment index (B,) and the fraction (B, 1) of t inside it; t is clamped to [0, 1]."""
        scaled = t.clamp(0.0, 1.0) * self.t_pred
        index = scaled.floor().long().clamp(max=self.t_pred - 1)
        return index, (scaled - index).unsqueeze(-1)

    def _endpoints(self, index: Tensor) -> tuple[Tensor, Tensor]:
        batch = torch.arange(self.knots.shape[0], device=self.knots.device)
        return self.knots[batch, index], self.knots[batch, index + 1]

    def position(self, t: Tensor) -> Tensor:
        """xi(t): (B,) times -> (B, D) positions."""
        index, frac = self._segment(t)
        start, end = self._endpoints(index)
        return start + frac.to(start.dtype) * (end - start)

    def velocity(self, t: Tensor) -> Tensor:
        """xi_dot(t) with respect to the rescaled time: (B,) -> (B, D)."""
        index, _ = self._segment(t)
        start, end = self._endpoints(index)
        return (end - start) * self.t_pred
