"""Min-max normaliser to [-1, 1]; its statistics travel inside every checkpoint.

Wrong normalisation is the most common silent bug in policy deployment, so the statistics are
fitted once on the training split and saved with the model, never recomputed at run time.
"""
from __future__ import annotations

import torch
from torch import Tensor

_MIN_RANGE = 1e-2  # below this a dimension is noise, not signal (see the class docstring)


class MinMaxNormalizer:
    """x_n = 2 (x - min) / (max - min) - 1 per dimension.

    A dimension whose range is below 1e-2 (e.g. a gripper reading 0.999999..1 in every demo)
    is centred but not scaled: scaling it by 2 / range would turn a 1e-3 sensor wobble at run
    time into an input hundreds of units outside anything the network saw.
    """

    def __init__(self, minimum: Tensor, maximum: Tensor) -> None:
        if minimum.shape != maximum.shape or minimum.ndim != 1:
            raise ValueError(
                f"min/max must be 1-D of equal shape, got {tuple(minimum.shape)} and "
                f"{tuple(maximum.shape)}"
            )
        if not (torch.isfinite(minimum).all() and torch.isfinite(maximum).all()):
            raise ValueError("normaliser statistics must be finite")
        if (maximum < minimum).any():
            raise ValueError("normaliser max must be >= min in every dimension")
        self.minimum = minimum.detach().clone()
        self.maximum = maximum.detach().clone()
        self._cache: dict[tuple, tuple[Tensor, ...]] = {}  # per (device, dtype)

    @classmethod
    def fit(cls, data: Tensor) -> "MinMaxNormalizer":
        """Fit on data (..., D), reducing over every leading dimension."""
        flat = data.reshape(-1, data.shape[-1])
        return cls(flat.min(dim=0).values, flat.max(dim=0).values)

    @property
    def dim(self) -> int:
        return self.minimum.shape[0]

    def _scale_offset(self, like: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """(scale, offset) and the inverse map's, computed once per device and dtype: 8 ops
        a call cost a streamed step ~30 us; each map is then one fused op (addcmul)."""
        key = (like.device, like.dtype)
        if key not in self._cache:
            with torch.no_grad():
                scale, offset = self._compute_scale_offset(like)
                self._cache[key] = (scale, offset, 1.0 / scale, -offset / scale)
        return self._cache[key]

    def _compute_scale_offset(self, like: Tensor) -> tuple[Tensor, Tensor]:
        lo = self.minimum.to(device=like.device, dtype=like.dtype)
        hi = self.maximum.to(device=like.device, dtype=like.dtype)
        span = hi - lo
        scale = torch.where(span > _MIN_RANGE, 2.0 / span, torch.ones_like(span))
        offset = -1.0 - lo * scale
        offset = torch.where(span > _MIN_RANGE, offset, -(lo + hi) / 2.0)
        return scale, offset

    def normalize(self, x: Tensor) -> Tensor:
        self._check(x)
        scale, offset, _, _ = self._scale_offset(x)
        return torch.addcmul(offset, x, scale)

    def unnormalize(self, x: Tensor) -> Tensor:
        self._check(x)
        _, _, inverse, inverse_offset = self._scale_offset(x)
        return torch.addcmul(inverse_offset, x, inverse)

    def _check(self, x: Tensor) -> None:
        if x.shape[-1] != self.dim:
            raise ValueError(f"normaliser has {self.dim} dims, input has {x.shape[-1]}")

    def state_dict(self) -> dict[str, Tensor]:
        return {"min": self.minimum, "max": self.maximum}

    @classmethod
    def from_state_dict(cls, state: dict[str, Tensor]) -> "MinMaxNormalizer":
        missing = {"min", "max"} - set(state)
        if missing:
            raise ValueError(f"normaliser state is missing {sorted(missing)}")
        return cls(state["min"], state["max"])
