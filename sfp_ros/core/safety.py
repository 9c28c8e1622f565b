"""Safety filter between the integrator and the robot: limits with margin, finite values.

Every setpoint passes through it before publishing, so a bad network output (NaN, a jump, a
joint past its limit) can never reach the FR3, which would abort with a reflex or worse.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRIPPER_TOLERANCE = 0.01  # clamping a learned 1.003 to 1 is routine, not worth reporting


@dataclass(frozen=True)
class SafetyLimits:
    """Attributes:
        q_min, q_max: (7,) joint position limits (rad).
        dq_max: (7,) joint velocity limits (rad/s).
        ddq_max: (7,) joint acceleration limits (rad/s^2).
        position_margin: kept away from q_min / q_max (rad).
        velocity_scale, acceleration_scale: fractions of dq_max / ddq_max allowed.
    """

    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    ddq_max: np.ndarray
    position_margin: float = 0.05
    velocity_scale: float = 0.8
    acceleration_scale: float = 0.8

    def __post_init__(self) -> None:
        shapes = {np.shape(v) for v in (self.q_min, self.q_max, self.dq_max, self.ddq_max)}
        if len(shapes) != 1:
            raise ValueError(f"limit arrays must share one shape, got {shapes}")
        if np.any(self.q_max - self.q_min <= 2 * self.position_margin):
            raise ValueError("position_margin leaves no room between q_min and q_max")
        if self.position_margin < 0:
            raise ValueError(f"position_margin must be >= 0, got {self.position_margin}")
        for name in ("velocity_scale", "acceleration_scale"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {getattr(self, name)}")


@dataclass(frozen=True)
class FilterResult:
    """setpoint: (8,) filtered arm + gripper; clipped: which limit changed it (or '')."""

    setpoint: np.ndarray
    clipped: str


class SafetyFilter:
    """Clamps each setpoint to position, velocity and acceleration limits at a fixed dt.

    Velocity and acceleration are finite differences of consecutive *filtered* setpoints, the
    same quantities the robot's motion generator checks. Near a position bound the velocity is
    limited further so the joint can always brake in time (as libfranka's position-dependent
    velocity limits do), instead of hitting the bound with an infinite deceleration.
    """

    def __init__(self, limits: SafetyLimits, dt: float) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        self.limits = limits
        self.dt = dt
        self._last: np.ndarray | None = None
        self._velocity = np.zeros_like(limits.q_min)

    def reset(self, setpoint: np.ndarray) -> None:
        """Start from a known (e.g. measured) setpoint at rest."""
        self._last = np.asarray(setpoint, dtype=np.float64).copy()
        self._velocity = np.zeros_like(self.limits.q_min)

    def __call__(self, setpoint: np.ndarray) -> FilterResult:
        """Raises ValueError for non-finite or wrongly sized input (the caller holds)."""
        setpoint = np.asarray(setpoint, dtype=np.float64)
        n = self.limits.q_min.shape[0]
        if setpoint.shape != (n + 1,):
            raise ValueError(f"setpoint must have {n + 1} values, got {setpoint.shape}")
        if not np.isfinite(setpoint).all():
            raise ValueError("setpoint contains non-finite values")
        if self._last is None:
            raise RuntimeError("SafetyFilter.reset() must be called first")
        lim, clipped = self.limits, []
        q = setpoint[:n]
        lo, hi = lim.q_min + lim.position_margin, lim.q_max - lim.position_margin
        if np.any((q < lo) | (q > hi)):
            clipped.append("position")
            q = np.clip(q, lo, hi)
        last, dt = self._last[:n], self.dt
        a = lim.ddq_max * lim.acceleration_scale
        v_max = lim.dq_max * lim.velocity_scale
        # fastest v with v dt + v^2 / 2a <= room: after this step the joint can still stop
        # before its bound decelerating at a (so braking never needs more than a)
        brake_hi = -a * dt + np.sqrt((a * dt) ** 2 + 2 * a * np.maximum(hi - last, 0))
        brake_lo = -a * dt + np.sqrt((a * dt) ** 2 + 2 * a * np.maximum(last - lo, 0))
        v_hi = np.minimum(np.minimum(self._velocity + a * dt, v_max), brake_hi)
        v_lo = np.maximum(np.maximum(self._velocity - a * dt, -v_max), -brake_lo)
        v_lo = np.minimum(v_lo, v_hi)  # braking for a bound wins over the acceleration limit
        velocity = (q - last) / dt
        if np.any((velocity < v_lo) | (velocity > v_hi)):
            clipped.append("velocity/acceleration")
            velocity = np.clip(velocity, v_lo, v_hi)
            q = np.clip(last + velocity * dt, lo, hi)
            velocity = (q - last) / dt
        gripper = float(np.clip(setpoint[n], 0.0, 1.0))
        if abs(gripper - setpoint[n]) > GRIPPER_TOLERANCE:
            clipped.append("gripper")
        out = np.concatenate([q, [gripper]])
        self._last, self._velocity = out, velocity
        return FilterResult(setpoint=out.copy(), clipped="+".join(clipped))
