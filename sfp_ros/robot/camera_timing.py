"""When the simulated RealSense exposes a frame and when the frame is published.

One model for the ROS bridge, the recorder (collect) and the ROS-free evaluation, so the policy
is trained and scored on frames as old as the ones policy_node gets: the camera runs at its own
rate (a D435 streams 30 Hz by default), asynchronous to the control ticks, and a frame reaches
its topic `latency` seconds after its exposure, stamped at the exposure as realsense-ros stamps
it. A policy tick then sees the newest frame published at or before it.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

D435_RATES = (6.0, 15.0, 30.0, 60.0, 90.0)  # the colour profiles realsense-ros offers


@dataclass(frozen=True)
class CameraTiming:
    """Attributes:
        rate: frames per second (30: the D435's default profile; 15 as an option).
        latency: s from a frame's exposure to its publication (sensor readout, driver,
            alignment; here rendering happens inside it). Frames are stamped at exposure.
    """

    rate: float = 30.0
    latency: float = 0.04

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise ValueError(f"camera rate must be > 0 Hz, got {self.rate}")
        if not (math.isfinite(self.latency) and 0 <= self.latency < 1.0):
            raise ValueError(f"camera latency must be in [0, 1) s, got {self.latency}")

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    def episode_phase(self, seed: int) -> float:
        """Offset of an episode's control ticks to the camera's frames, in [0, period): drawn
        from the episode seed on a stream of its own (the task's randomisation is unchanged),
        so recordings and evaluations see every offset, as the robot does (its camera runs
        on its own clock; at 30 Hz and 10 Hz control the offset stays for the episode)."""
        return float(np.random.default_rng([seed, 0xCA]).uniform(0.0, self.period))


class FrameSchedule:
    """Exposure instants on a clock and the frames waiting for their publication time.

    exposure_due(t) is asked once per physics step; hold() keeps a finished frame until
    released(t) hands it on at exposure + latency (at once, if it was finished later).
    hold() may be called from a render thread (a deque append is atomic)."""

    def __init__(self, timing: CameraTiming) -> None:
        self.timing = timing
        self._next = 0.0
        self._waiting: deque[tuple[float, Any]] = deque()

    def reset(self, t: float, phase: float = 0.0) -> None:
        """The next exposure at t + phase; frames still waiting are dropped (a new scene)."""
        self._next = t + phase
        self._waiting.clear()

    def exposure_due(self, t: float) -> bool:
        """True once per period, at the first call at or after the exposure instant."""
        if t + 1e-9 < self._next:
            return False
        self._next += self.timing.period
        if self._next <= t:  # the clock jumped (a stall): back on the rate from now
            self._next = t + self.timing.period
        return True

    def hold(self, exposure: float, frame: Any) -> None:
        self._waiting.append((exposure, frame))

    def released(self, t: float) -> list[tuple[float, Any]]:
        """Frames whose publication time (exposure + latency) is at or before t, oldest
        first, with their exposure times."""
        out = []
        while self._waiting:
            exposure = self._waiting[0][0]
            if exposure > t + 1e-9:  # exposed "later" than now: from before a reset(), whose
                self._waiting.popleft()  # clock restarted; it must not hold up the others
                continue
            if exposure + self.timing.latency > t + 1e-9:
                break
            out.append(self._waiting.popleft())
        return out

    def next_release(self) -> float:
        """Publication time of the oldest waiting frame (inf when none waits)."""
        return self._waiting[0][0] + self.timing.latency if self._waiting else math.inf
