"""libfranka-style checks on a joint setpoint stream: which commands would abort the FR3.

The real robot aborts with a reflex when the commanded motion leaves its position, velocity,
acceleration or jerk limits. The bridge follows commands anyway but counts each would-be
reflex by kind, so the sim is at least as strict as the robot. Derivatives are finite
differences of consecutive setpoints over the time each is given to be reached.
"""
from __future__ import annotations

from collections import Counter

import numpy as np

from sfp_ros.robot.fr3 import ARM_DOF, DDDQ_MAX, DDQ_MAX, DQ_MAX, Q_MAX, Q_MIN

KINDS = ("position_limits_violation", "velocity_limits_violation",
         "acceleration_discontinuity", "jerk_discontinuity")
# what libfranka checks of the commanded stream per command interface: the joint-position
# motion generator checks its position, velocity, acceleration and jerk; under torque control
# (JTC + PID on the effort interface, torques rate-limited by franka_hardware) the reference
# never reaches libfranka, only its position limits matter; measured velocities are checked
# in both (check_measured)
INTERFACE_KINDS = {"position": KINDS, "effort": KINDS[:1]}


class ReflexMonitor:
    def __init__(self, margin: float = 1e-3) -> None:
        self.margin = margin  # libfranka subtracts 1e-3 from every limit
        self.counts: Counter[str] = Counter()
        self.reset(None)

    def reset(self, q_rest: np.ndarray | None) -> None:
        """New motion from rest at q_rest (after an episode reset or a hold)."""
        self._last = None if q_rest is None else np.asarray(q_rest, dtype=np.float64).copy()
        self._velocity = np.zeros(ARM_DOF)
        self._acceleration = np.zeros(ARM_DOF)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def check(self, q: np.ndarray, duration: float, kinds: tuple[str, ...] = KINDS) -> list[str]:
        """Record setpoint q (ARM_DOF,) reached ``duration`` s after the previous one; returns
        the kinds (of ``kinds``) it violates."""
        if not duration > 0:
            raise ValueError(f"duration must be > 0, got {duration}")
        found = []
        if np.any(q < Q_MIN + self.margin) or np.any(q > Q_MAX - self.margin):
            found.append(KINDS[0])
        if self._last is not None:
            dt = duration
            velocity = (q - self._last) / dt
            acceleration = (velocity - self._velocity) / dt
            jerk = (acceleration - self._acceleration) / dt
            if np.any(np.abs(velocity) > DQ_MAX - self.margin):
                found.append(KINDS[1])
            if np.any(np.abs(acceleration) > DDQ_MAX - self.margin):
                found.append(KINDS[2])
            if np.any(np.abs(jerk) > DDDQ_MAX - self.margin):
                found.append(KINDS[3])
            self._velocity, self._acceleration = velocity, acceleration
        self._last = np.asarray(q, dtype=np.float64).copy()
        found = [k for k in found if k in kinds]
        self.counts.update(found)
        return found

    def check_measured(self, dq: np.ndarray) -> list[str]:
        """The measured joint velocities (ARM_DOF,) against the limits (checked in every mode)."""
        found = [KINDS[1]] if np.any(np.abs(dq) > DQ_MAX - self.margin) else []
        self.counts.update(found)
        return found
