"""The bridge's clock against the wall clock it is paced to (real_time_factor)."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Pacing:
    """Bridge time ``sim0`` at monotonic wall time ``wall0``, advancing ``rate`` times as
    fast as the wall clock (real_time_factor; 0: unpaced, as fast as it computes)."""

    wall0: float
    sim0: float
    rate: float

    def bridge_time(self, wall: float) -> float:
        """The bridge time the pacing puts at monotonic wall time ``wall``."""
        return self.sim0 + (wall - self.wall0) * self.rate

    def wall_time(self, bridge: float) -> float:
        """The monotonic wall time the pacing puts at bridge time ``bridge`` (paced only)."""
        return self.wall0 + (bridge - self.sim0) / self.rate

    def behind(self, bridge: float, wall: float) -> float:
        """How long (wall s) a simulation at bridge time ``bridge`` trails the wall clock at
        monotonic ``wall``: a loop that cannot keep up stamps its camera frames that much
        in the past, where the robot's camera would not (0 on time, and unpaced)."""
        if self.rate <= 0:
            return 0.0
        return max(wall - self.wall_time(bridge), 0.0)

    def arrival(self, received: float, wall: float, system: float) -> float:
        """The bridge time of a message DDS received at system time ``received``, read at
        monotonic ``wall`` = system ``system``: the receipt, not the moment a callback ran
        (the loop serves callbacks between its physics steps; a robot's controller takes a
        message as it comes). Unpaced: -inf, the next physics step."""
        if self.rate <= 0:
            return -math.inf
        return self.bridge_time(wall - max(system - received, 0.0))
