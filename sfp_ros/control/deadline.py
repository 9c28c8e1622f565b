"""A periodic loop on absolute deadlines, for the control tick (ROS-free).

An rclpy timer re-arms from when its callback ran and waits behind every other callback of
its executor, so delays accumulate. Here tick n is due at start + n * period on the steady
clock, whatever happened before; a tick that cannot start before its successor is due is
skipped and counted as missed (never run late twice), so the stream keeps its time grid.

The loop runs in the caller's thread and hands its idle time to `idle(timeout)` (policy_node
passes its MessageWait, so messages are handled between ticks in the same thread: no second
Python thread competes for the GIL with the tick). A sleep or wait wakes 0.1-0.8
ms late on a loaded or virtual machine, so the last `spin` seconds before a deadline are
busy-waited (a small share of a core at 100 Hz, most of one at 1 kHz). idle(0) is still
called once between two ticks whose gap is all spin window, so messages are never starved,
and once before a tick that is a period or more late (the tick before overran: a slow plan),
so it reads what queued meanwhile rather than finding its inputs stale.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

from sfp_ros.control.recent import RecentValues

IDLE_CHUNK = 0.05  # s: idle() is never asked to wait longer, so stop() is seen promptly
SPIN_WAIT = 0.0005  # s busy-waited before each deadline (policy_node's spin_wait default)
# s; sys.setswitchinterval of a process whose planner thread runs beside the tick: how long
# it can hold up a tick (Python's default is 5 ms)
PLANNER_SWITCH_INTERVAL = 2e-4


@dataclass
class DeadlineStats:
    """ticks run, deadlines missed (skipped), lateness (s) of the recent ticks' starts."""

    ticks: int = 0
    missed: int = 0
    lateness: RecentValues = field(default_factory=lambda: RecentValues(10000))


class DeadlineLoop:
    """Calls tick() at start + n * period (n = 1, 2, ...) until stop()."""

    def __init__(self, period: float, tick: Callable[[], None], spin: float = 0.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not period > 0:
            raise ValueError(f"period must be > 0, got {period}")
        if not 0.0 <= spin:
            raise ValueError(f"spin must be >= 0, got {spin}")
        self.period = period
        self.spin = spin
        self._tick = tick
        self._clock = clock
        self._due = clock() + period
        self._stopped = False
        self._idled = False  # idle() called since the last tick
        self.stats = DeadlineStats()

    def stop(self) -> None:
        """End run() after the current turn (from a tick or an idle callback)."""
        self._stopped = True

    def turn(self, idle: Callable[[float], None]) -> bool:
        """One step: idle until the spin window, busy-wait in it, or tick when due.
        Returns whether it ticked."""
        wait = self._due - self._clock()
        if wait > self.spin or (wait > 0 and not self._idled):
            idle(min(max(wait - self.spin, 0.0), IDLE_CHUNK))
            self._idled = True
            return False
        if wait > 0:
            return False  # busy-wait the last `spin` seconds
        late = -wait
        if late >= self.period and not self._idled:  # after an overrun: messages first
            idle(0.0)
            self._idled = True
            return False
        if late >= self.period:  # its successor is due already: skip to the grid
            skipped = int(late // self.period)
            self.stats.missed += skipped
            self._due += skipped * self.period
            late -= skipped * self.period
        self.stats.lateness.append(late)
        self.stats.ticks += 1
        self._due += self.period
        self._idled = False
        self._tick()
        return True

    def run(self, idle: Callable[[float], None] = time.sleep) -> None:
        """turn() until stop()."""
        while not self._stopped:
            self.turn(idle)
