"""The per-sub-step part of VelocityMLP in numpy, for batch-1 streaming on a CPU.

Within a chunk only the state path depends on x (the time embedding and every FiLM modulation
are fixed, see VelocityMLP.prepare_chunk). That path is ~25 tiny ops on (1, 256) vectors,
where torch's per-op dispatch (~6 us each) costs several times the arithmetic; numpy's is
~1 us, and the weights are exported once. Equal to the eager network within float32 rounding
(tested to 1e-5). On a GPU the torch path stays (kernels there are queued asynchronously).
"""
from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING, Callable

import numpy as np
import torch
from torch import Tensor

if TYPE_CHECKING:
    from sfp_ros.core.networks import VelocityMLP

_MISH_CLIP = 20.0  # tanh(softplus(y)) is 1 to float32 precision above this; avoids overflow


def _array(tensor: Tensor) -> np.ndarray:
    """A float32 numpy copy."""
    return tensor.detach().cpu().numpy().astype(np.float32)


def _linear(layer: torch.nn.Linear) -> tuple[np.ndarray, np.ndarray]:
    """(W^T (in, out), b (1, out)) float32 copies: x @ W^T + b is the layer."""
    return _array(layer.weight).T, _array(layer.bias)[None]


def _mish(y: np.ndarray) -> np.ndarray:
    """y tanh(softplus(y)) = y n / (n + 2), n = e^y (e^y + 2): two ops fewer than log1p."""
    u = np.exp(np.minimum(y, _MISH_CLIP))
    n = u * (u + 2.0)
    return y * n / (n + 2.0)


class NumpyStatePath:
    """A network's state path in numpy float32; chunk(times, cond) gives step(x (B, S), k).

    FiLM is linear in [time embedding, cond], so its time part is computed once per set of
    flow times (the same every chunk) and its cond part once per chunk: a chunk start costs
    one small product per block, whatever the number of sub-steps.
    """

    def __init__(self, net: "VelocityMLP") -> None:
        hidden, embed = net.config.hidden_dim, net.config.time_embed_dim
        self.hidden = hidden
        self.time_embedding = net.time_embedding
        self._mean = np.full((hidden, 1), 1.0 / hidden, dtype=np.float32)  # a mean as a matmul
        self.input = _linear(net.input)
        self.blocks = [(self._norm(b.norm), _linear(b.fc1), _linear(b.fc2)) for b in net.blocks]
        films = [_linear(b.film) for b in net.blocks]  # columns: [time embedding, cond]
        self._film_time = [(w[:embed], bias) for w, bias in films]
        self._film_cond = [w[embed:] for w, _ in films]
        self.output_norm = self._norm(net.output[0])
        self.output = _linear(net.output[2])
        self._time_parts: tuple[Tensor | None, list] = (None, [])  # the last chunk's times

    @staticmethod
    def _norm(norm: torch.nn.LayerNorm) -> tuple[np.ndarray, np.ndarray, float]:
        return _array(norm.weight)[None], _array(norm.bias)[None], norm.eps

    def _layer_norm(self, h: np.ndarray, norm: tuple[np.ndarray, np.ndarray, float]
                    ) -> np.ndarray:
        weight, bias, eps = norm
        d = h - h @ self._mean
        return d * (weight / np.sqrt((d * d) @ self._mean + eps)) + bias

    def _time_part(self, times: Tensor) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per block (1 + gamma_t, beta_t), each (K, 1, hidden): FiLM of the time alone."""
        cached, parts = self._time_parts
        if cached is times or (cached is not None and cached.shape == times.shape
                               and torch.equal(cached, times)):
            return parts
        with torch.no_grad():
            embedding = self.time_embedding(times.float()).cpu().numpy()
        parts = []
        for w, b in self._film_time:
            g = (embedding @ w + b)[:, None]
            parts.append((1.0 + g[..., :self.hidden], g[..., self.hidden:]))
        self._time_parts = (times, parts)
        return parts

    def chunk(self, times: Tensor, cond: Tensor | None) -> Callable[[Tensor, int], Tensor]:
        """step(x, k) -> velocity at flow time times[k] with conditioning cond (B, C)."""
        c = None if cond is None else _array(cond)
        modulations = []
        for (t_scale, t_shift), w in zip(self._time_part(times), self._film_cond):
            if c is None:
                modulations.append((t_scale, t_shift, 0.0, 0.0))
            else:
                g = c @ w  # (B, 2 hidden)
                modulations.append((t_scale, t_shift, g[:, :self.hidden], g[:, self.hidden:]))
        return partial(self._step, modulations)

    def _step(self, modulations: list[tuple], x: Tensor, k: int) -> Tensor:
        w, b = self.input
        h = x.numpy() @ w + b
        for (norm, (w1, b1), (w2, b2)), (t_scale, t_shift, c_scale, c_shift) in \
                zip(self.blocks, modulations):
            y = _mish(self._layer_norm(h, norm)) @ w1 + b1
            h = h + _mish(y * (t_scale[k] + c_scale) + (t_shift[k] + c_shift)) @ w2 + b2
        w, b = self.output
        return torch.from_numpy(_mish(self._layer_norm(h, self.output_norm)) @ w + b)
