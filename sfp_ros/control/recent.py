"""The recent values of a per-tick measure, summarised cheaply enough for the control thread.

policy_node's 1 Hz diagnostics summarised five deques with np.array(list(deque)) and nine
np.percentile calls (0.15 ms each, mostly overhead): 2 ms p50 and 12 ms p99 on the thread
that ticks, so at 1 kHz every report cost 2-12 ticks (~1% missed). A ring buffer in a numpy
array, one copy and one sort: 0.1 ms for 10 000 values.
"""
from __future__ import annotations

from typing import Iterator

import numpy as np


class RecentValues:
    """The last ``capacity`` values appended; percentiles as np.percentile's (linear)."""

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self._values = np.empty(capacity)
        self._count = 0

    def append(self, value: float) -> None:
        self._values[self._count % len(self._values)] = value
        self._count += 1

    def __len__(self) -> int:
        return min(self._count, len(self._values))

    def values(self) -> np.ndarray:
        """Oldest first."""
        if self._count <= len(self._values):
            return self._values[:self._count].copy()
        split = self._count % len(self._values)
        return np.concatenate([self._values[split:], self._values[:split]])

    def __iter__(self) -> Iterator[float]:
        return iter(self.values().tolist())

    def summary(self, percentiles: tuple[float, ...] = (50.0, 99.0),
                empty: float = 0.0) -> tuple[float, ...]:
        """The percentiles, then the maximum; each ``empty`` before the first value."""
        n = len(self)
        if n == 0:
            return (empty,) * (len(percentiles) + 1)
        ordered = np.sort(self._values[:n])
        position = np.asarray(percentiles) / 100.0 * (n - 1)
        low = np.floor(position).astype(int)
        high = np.minimum(low + 1, n - 1)
        value = ordered[low] + (position - low) * (ordered[high] - ordered[low])
        return (*value.tolist(), float(ordered[-1]))
