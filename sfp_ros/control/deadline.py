"""A periodic loop on absolute deadlines, for the control tick (ROS-free).

An rclpy timer re-arms from when its callback ran and shares one executor thread with every
subscription, so a burst of messages or a slow callback delays the tick and the delay
accumulates. Here tick n is due at start + n * period on the steady clock, whatever happened
before; a tick that cannot start before its successor is due is skipped and counted as
missed (never run late twice), so the stream keeps its time grid.
"""
from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable


@dataclass
class DeadlineStats:
    """ticks run, deadlines missed (skipped), lateness (s) of the recent ticks' starts."""

    ticks: int = 0
    missed: int = 0
    lateness: deque = field(default_factory=lambda: deque(maxlen=10000))


class DeadlineLoop:
    """Calls tick() at start + n * period (n = 1, 2, ...) on its own thread until stop()."""

    def __init__(self, period: float, tick: Callable[[], None], name: str = "sfp-control",
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if not period > 0:
            raise ValueError(f"period must be > 0, got {period}")
        self.period = period
        self._tick = tick
        self._clock, self._sleep = clock, sleep
        self._name = name
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.stats = DeadlineStats()

    def start(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self.run, name=self._name, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Returns once the tick in progress (if any) has finished."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        self._thread = None

    def run(self) -> None:
        """The loop itself (start() runs it on a thread)."""
        due = self._clock() + self.period
        while not self._stop.is_set():
            wait = due - self._clock()
            if wait > 0:
                self._sleep(min(wait, 0.05))  # wake at least every 50 ms to see stop()
                continue
            late = -wait
            if late >= self.period:  # its successor is due already: skip to the grid
                skipped = int(late // self.period)
                self.stats.missed += skipped
                due += skipped * self.period
                late -= skipped * self.period
            self.stats.lateness.append(late)
            self.stats.ticks += 1
            self._tick()
            due += self.period
