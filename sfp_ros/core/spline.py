"""Control ticks between Euler steps of a flow: a uniform cubic B-spline over the steps.

Above ~100 Hz an Euler step per tick buys nothing the arm can feel (the demonstrations are
10 Hz) but costs a forward every tick, and the learned field's small ripples in t become
jerk at 1 kHz. Here the flow is integrated every ``ticks`` ticks and the ticks between
follow the cubic B-spline whose control points are the Euler steps: position, velocity and
acceleration are continuous, its jerk is the steps' third difference (what the flow itself
bends), and it passes within h^2 |a''| / 6 of each step (h: an Euler step's duration; ~3e-5
rad at 100 Hz steps). A stream begins exactly at its start and ends exactly at its last
Euler step, with the flow's velocity there (its ends are extended linearly); SFP runs one
over a chunk's whole horizon, so the chunk's end is inside it and has no corner. The
spline needs the step after a segment: the stream computes one Euler step ahead, on the
tick ``phase`` of each segment (two streams at once, a chunk and the one it fades from,
take different phases so that no tick runs two forwards). A ``deferred`` stream only marks
that step due on that tick (phase 0: the segment's first) and computes it in prefetch(),
which a control loop calls after publishing; a step still due when its segment begins is
computed there. Its next prefetch() builds the next segment's ticks from it, so the tick
that begins a segment only reads them (at 1 kHz, one tick in ten spent ~0.1 ms on that).
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import torch
from torch import Tensor

MAX_EULER_SUBSTEPS = 10  # Euler steps per demo action at most (100 Hz at a 10 Hz demo rate)


def euler_substeps(substeps: int, most: int = MAX_EULER_SUBSTEPS) -> int:
    """The largest divisor of ``substeps`` (control ticks per demo action) that is at most
    ``most`` (<= MAX_EULER_SUBSTEPS): Euler steps per demo action; the ticks between are
    interpolated."""
    if not 1 <= most <= MAX_EULER_SUBSTEPS:
        raise ValueError(f"Euler steps per demo action must be in 1..{MAX_EULER_SUBSTEPS}, "
                         f"got {most}")
    return max(d for d in range(1, min(substeps, most) + 1) if substeps % d == 0)


class SplineStream:
    """Each call: the action (B, D) of the next tick, ``ticks`` calls per Euler step.
    ``step()`` gives the next Euler step's action (one forward), ``steps`` of them after
    ``start``; the stream ends at the last one. ``row()`` is a call that gives instead what
    ``rows`` maps the tick's action to, computed a segment at a time (SFP: the setpoint a
    control loop publishes, so a tick at 1 kHz runs no tensor operation)."""

    def __init__(self, step: Callable[[], Tensor], start: Tensor, ticks: int,
                 steps: int, phase: int = 0, deferred: bool = False,
                 rows: Callable[[Tensor], np.ndarray] | None = None) -> None:
        if ticks < 1 or steps < 1 or not 0 <= phase < ticks:
            raise ValueError(f"need ticks, steps >= 1 and phase in [0, ticks), got {ticks}, "
                             f"{steps}, {phase}")
        self._step, self._ticks, self._left, self._phase = step, ticks, steps, phase
        self._rows_of = rows
        self._rows: np.ndarray | None = None  # rows(the current segment's ticks)
        self._ahead: Tensor | None = None  # the next segment's new step, computed early
        self._deferred, self._due = deferred, False  # due: prefetch() would compute it
        self._points: list[Tensor] = [start]  # p_n-1 (once known), p_n, p_n+1, p_n+2
        self._segments = steps  # segments not yet begun
        self._tick = ticks  # ticks done in the current segment (none begun yet)
        self._s = torch.arange(1, ticks + 1, dtype=torch.float64) / ticks
        self._values: Tensor | None = None  # the current segment's ticks (ticks, B, D)
        self._prepared: tuple[list[Tensor], Tensor, np.ndarray | None] | None = None  # next

    def _segment(self) -> None:
        """The next segment's cubic c0 + c1 s + c2 s^2 + c3 s^3, s in [0, 1]."""
        if self._segments == 0:
            raise RuntimeError("the stream's Euler steps are used up")
        if self._prepared is not None:  # by prefetch(), from _ahead
            (self._points, self._values, self._rows), self._prepared = self._prepared, None
            self._ahead = None
            self._segments -= 1
            self._tick = 0
            return
        points = self._points
        if self._values is None:  # the first: extend the start linearly backwards
            points.append(self._next())
            points.insert(0, 2 * points[0] - points[1])
        else:
            points.pop(0)
        if len(points) < 4:
            self._due = False
            if self._ahead is not None:
                points.append(self._ahead)
                self._ahead = None
            else:
                points.append(self._next() if self._left else 2 * points[2] - points[1])
        self._values = self._ticks_of(points)
        self._rows = self._rows_in(self._values)
        self._segments -= 1
        self._tick = 0

    def _ticks_of(self, points: list[Tensor]) -> Tensor:
        """The segment's ticks at once (s = 1/ticks .. 1): six ops a segment, not a tick."""
        p0, p1, p2, p3 = points
        c0, c1, c2, c3 = ((p0 + 4 * p1 + p2) / 6, (p2 - p0) / 2, (p0 + p2) / 2 - p1,
                          (p3 - p0) / 6 + (p1 - p2) / 2)
        s = self._s.to(device=p0.device, dtype=p0.dtype).reshape(-1, *([1] * p0.dim()))
        return c0 + s * (c1 + s * (c2 + s * c3))

    def _rows_in(self, values: Tensor) -> np.ndarray | None:
        return None if self._rows_of is None else self._rows_of(values)

    def _next(self) -> Tensor:
        self._left -= 1
        return self._step()

    def prefetch(self) -> bool:
        """Compute the Euler step due (deferred streams), or else the next segment's ticks
        once that step is known; whether there was anything to do."""
        if self._due:
            self._due = False
            self._ahead = self._next()
            return True
        if self._ahead is None or self._prepared is not None or self._values is None \
                or self._segments == 0:
            return False
        points = self._points[1:] + [self._ahead]
        values = self._ticks_of(points)
        self._prepared = (points, values, self._rows_in(values))
        return True

    def __call__(self) -> Tensor:
        if self._advance():
            return self._points[2]  # the last Euler step, exactly
        return self._values[self._tick - 1]

    def row(self) -> np.ndarray:
        """A call, as ``rows`` maps its action (views of one array a segment: read only)."""
        if self._advance():
            return self._rows_of(self._points[2].unsqueeze(0))[0]
        return self._rows[self._tick - 1]

    def _advance(self) -> bool:
        """On to the next tick; whether it is the stream's last."""
        if self._tick == self._ticks:
            self._segment()
        self._tick += 1
        if self._left and self._ahead is None:
            if self._deferred and self._tick == max(self._phase, 1):  # after a publish
                self._due = True
            elif self._tick == self._phase:
                self._ahead = self._next()
        return self._tick == self._ticks and self._segments == 0
