"""Safety filter between the integrator and the robot: hard limits kept from any state.

Every setpoint passes through it before publishing, so a bad network output (NaN, a jump, a
joint past its limit) can never reach the FR3, which aborts with a reflex on any command whose
position, velocity, acceleration or jerk leaves its limits.

The filter is a per-joint discrete-time system with state (q, v, a): v and a are the finite
differences of consecutive outputs, the same quantities the robot's motion generator checks.
Each tick it picks the next acceleration a' (hence v' = v + a' dt, q' = q + v' dt) from

    |a' - a| <= J dt,  |a'| <= A                          (jerk, acceleration)
    v' + max(a', 0)^2 / 2J <= V,  v' - min(a', 0)^2 / 2J >= -V   (velocity, with jerk ramp)
    reach_high(q', v', a') <= wall_high,  reach_low(...) >= wall_low   (position)

where reach_* is where the joint stops when braking at the jerk and acceleration limits. Each
constraint is a certificate: if it holds now, the braking action keeps it holding next tick
(see the module tests), so a feasible a' always exists and the outputs stay inside the limits
from any start at rest, for any target sequence and rate. Targets are clamped to the band
`position_margin` inside the hard limits; a joint that starts inside that band has its wall
at its start position, shrinking as it glides back in, so it never jumps.

A target the joint cannot meet exactly is approached as fast as the limits allow without
overshooting it, judged relative to the target's own motion (its velocity from the last two
targets): a static target is approached and held, a moving stream the joint fell behind
(a start from rest into motion, a step) is caught up with and then passed through exactly
again; judged against a static target, a moving one would be chased with full braking at
every tick and never rejoined.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRIPPER_TOLERANCE = 0.01  # clamping a learned 1.003 to 1 is routine, not worth reporting
BISECTION_STEPS = 16  # resolution: the acceleration box (<= 2 A) / 2^16
REST_VELOCITY = 1e-4  # rad/s below which a braking joint counts as stopped


@dataclass(frozen=True)
class SafetyLimits:
    """Attributes:
        q_min, q_max: (n,) hard joint position limits (rad).
        dq_max, ddq_max, dddq_max: (n,) velocity, acceleration, jerk limits (rad/s^k).
        position_margin: targets are kept this far inside q_min / q_max (rad).
        velocity_scale, acceleration_scale, jerk_scale: fractions of the limits allowed.
    """

    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    ddq_max: np.ndarray
    dddq_max: np.ndarray
    position_margin: float = 0.05
    velocity_scale: float = 0.8
    acceleration_scale: float = 0.8
    jerk_scale: float = 0.8

    def __post_init__(self) -> None:
        arrays = (self.q_min, self.q_max, self.dq_max, self.ddq_max, self.dddq_max)
        shapes = {np.shape(v) for v in arrays}
        if len(shapes) != 1 or len(next(iter(shapes))) != 1:
            raise ValueError(f"limit arrays must be 1-D of one shape, got {shapes}")
        if not all(np.isfinite(v).all() for v in arrays):
            raise ValueError("limits must be finite")
        if not (np.all(self.dq_max > 0) and np.all(self.ddq_max > 0)
                and np.all(self.dddq_max > 0)):
            raise ValueError("velocity, acceleration and jerk limits must be > 0")
        if not self.position_margin >= 0:
            raise ValueError(f"position_margin must be >= 0, got {self.position_margin}")
        if np.any(self.q_max - self.q_min <= 2 * self.position_margin):
            raise ValueError("position_margin leaves no room between q_min and q_max")
        for name in ("velocity_scale", "acceleration_scale", "jerk_scale"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {getattr(self, name)}")

    @property
    def dof(self) -> int:
        return len(self.q_min)


@dataclass(frozen=True)
class FilterResult:
    """setpoint: (n + 1,) filtered joints + gripper; clipped: which limits changed it ('')."""

    setpoint: np.ndarray
    clipped: str


def reach_high(q: np.ndarray, v: np.ndarray, a: np.ndarray, A: np.ndarray,
               J: np.ndarray) -> np.ndarray:
    """Highest position reached when upward motion brakes at jerk J, deceleration A.

    The acceleration falls from a to -A in (a + A) / J; the velocity meanwhile peaks at
    v + max(a, 0)^2 / 2J at most; then the joint decelerates at A.
    """
    return q + _braking_distance(v + np.maximum(a, 0.0) ** 2 / (2 * J), a + A, A, J)


def reach_low(q: np.ndarray, v: np.ndarray, a: np.ndarray, A: np.ndarray,
              J: np.ndarray) -> np.ndarray:
    """Lowest position reached when downward motion brakes: -reach_high(-q, -v, -a),
    written out (it runs every tick)."""
    return q - _braking_distance(np.minimum(a, 0.0) ** 2 / (2 * J) - v, A - a, A, J)


def _braking_distance(peak: np.ndarray, ramp: np.ndarray, A: np.ndarray,
                      J: np.ndarray) -> np.ndarray:
    """How far a joint goes braking from velocity peak (clipped at rest) while its
    acceleration ramps down by ``ramp`` at J, then at deceleration A."""
    peak = np.maximum(peak, 0.0)
    return peak * (np.maximum(ramp, 0.0) / J) + peak ** 2 / (2 * A)


class SafetyFilter:
    """Keeps a setpoint stream at a fixed dt inside position, velocity, acceleration and jerk
    limits; feasible streams pass unchanged."""

    def __init__(self, limits: SafetyLimits, dt: float) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be > 0, got {dt}")
        self.limits = limits
        self.dt = dt
        lim = limits
        self._V = lim.dq_max * lim.velocity_scale
        self._A = lim.ddq_max * lim.acceleration_scale
        self._J = lim.dddq_max * lim.jerk_scale
        self._lo = lim.q_min + lim.position_margin
        self._hi = lim.q_max - lim.position_margin
        self._per_joint = tuple(zip(*(x.tolist() for x in (  # per joint for _exact
            self._lo, self._hi, self._A, self._J, self._V))))
        self._q: np.ndarray | None = None
        self._gripper = 1.0

    # ---- state ------------------------------------------------------------------------------
    def reset(self, setpoint: np.ndarray) -> None:
        """Start at rest from a known (measured) setpoint, joints + gripper."""
        setpoint = self._check(setpoint)
        n = self.limits.dof
        self._q = setpoint[:n].copy()
        self._v = np.zeros(n)
        self._a = np.zeros(n)
        self._gripper = float(np.clip(setpoint[n], 0.0, 1.0))
        self._stop: np.ndarray | None = None
        self._last_target: np.ndarray | None = None  # for the target stream's velocity
        self._reach: tuple[np.ndarray, np.ndarray] | None = None  # (high, low) of this state
        # a start inside the margin band (or beyond a hard limit) walls the joint at its start
        self._wall_hi = np.maximum(self._hi, self._q)
        self._wall_lo = np.minimum(self._lo, self._q)

    def forget(self) -> None:
        """The arm's pose is unknown (reset, moved externally): reset() before the next use."""
        self._q = None

    @property
    def started(self) -> bool:
        return self._q is not None

    @property
    def velocity(self) -> np.ndarray:
        return self._v.copy()

    @property
    def at_rest(self) -> bool:
        return bool(np.all(np.abs(self._v) < REST_VELOCITY))

    @property
    def setpoint(self) -> np.ndarray:
        """The last output (joints + gripper)."""
        return np.concatenate([self._q, [self._gripper]])

    def _check(self, setpoint: np.ndarray) -> np.ndarray:
        setpoint = np.asarray(setpoint, dtype=np.float64)
        n = self.limits.dof
        if setpoint.shape != (n + 1,):
            raise ValueError(f"setpoint must have {n + 1} values, got shape {setpoint.shape}")
        if not np.isfinite(setpoint).all():
            raise ValueError("setpoint contains non-finite values")
        return setpoint

    # ---- one tick ---------------------------------------------------------------------------
    def __call__(self, setpoint: np.ndarray) -> FilterResult:
        """Filter the next setpoint. Raises ValueError for non-finite or wrongly sized input
        (the caller holds); RuntimeError before reset()."""
        setpoint = self._check(setpoint)
        if self._q is None:
            raise RuntimeError("SafetyFilter.reset() must be called first")
        n = self.limits.dof
        clipped = []
        # np.minimum / np.maximum, not np.clip: at 1 kHz the filter is half of a tick
        target = np.minimum(np.maximum(setpoint[:n], self._lo), self._hi)
        if (target != setpoint[:n]).any():
            clipped.append("position")
        self._stop = None
        previous, self._last_target = self._last_target, target
        if not self._exact(target):
            self._shrink_walls()
            target_velocity = np.zeros(n) if previous is None else (target - previous) / self.dt
            if self._step(target, target_velocity):
                clipped.append("dynamics")
        gripper = min(max(float(setpoint[n]), 0.0), 1.0)
        if abs(gripper - setpoint[n]) > GRIPPER_TOLERANCE:
            clipped.append("gripper")
        self._gripper = gripper
        return FilterResult(setpoint=self.setpoint, clipped="+".join(clipped))

    def brake(self) -> FilterResult:
        """One tick towards rest where the joints can stop (a hold that never jerks)."""
        if self._q is None:
            raise RuntimeError("SafetyFilter.reset() must be called first")
        if self._stop is None:  # where it can stop, fixed when braking begins
            A, J, q, v, a = self._A, self._J, self._q, self._v, self._a
            stop = np.where(v >= 0, reach_high(q, v, a, A, J), reach_low(q, v, a, A, J))
            self._stop = np.clip(stop, self._wall_lo, self._wall_hi)
            self._last_target = None
        if not self._exact(self._stop):
            self._shrink_walls()
            self._step(self._stop, np.zeros(self.limits.dof))
        return FilterResult(setpoint=self.setpoint, clipped="")

    def _shrink_walls(self) -> None:
        """Walls shrink to where the joint can stop, never below the band (the ticks
        `_exact` cannot move exactly)."""
        reach = self._reach
        if reach is None:
            q, v, a, A, J = self._q, self._v, self._a, self._A, self._J
            reach = reach_high(q, v, a, A, J), reach_low(q, v, a, A, J)
        self._reach = None
        self._wall_hi = np.maximum(self._hi, np.minimum(self._wall_hi, reach[0]))
        self._wall_lo = np.minimum(self._lo, np.maximum(self._wall_lo, reach[1]))

    def _exact(self, target: np.ndarray) -> bool:
        """Most ticks: move to the target itself if that meets every certificate (checked
        directly, as `_step` would bound it, on the walls `_shrink_walls` would give);
        nothing changes unless it does. In Python floats, joint by joint: on 7 joints each
        numpy operation costs more than its arithmetic (in numpy this was 40% of a 1 kHz
        tick). The stopping reach of the state it moves to is kept for the next tick's
        walls, so a feasible tick costs two reach evaluations, not four; the velocity
        certificates' peaks are the reaches' own, and every operation is as in reach_high /
        reach_low (bit-identical)."""
        reach = self._reach
        if reach is None:
            q, v, a, A, J = self._q, self._v, self._a, self._A, self._J
            reach = reach_high(q, v, a, A, J), reach_low(q, v, a, A, J)
        dt = self.dt
        moved = []
        for x, q, v, a, wall_hi, wall_lo, reach_hi, reach_lo, (lo, hi, A, J, V) in zip(
                target.tolist(), self._q.tolist(), self._v.tolist(), self._a.tolist(),
                self._wall_hi.tolist(), self._wall_lo.tolist(), reach[0].tolist(),
                reach[1].tolist(), self._per_joint):
            exact = ((x - q) / dt - v) / dt
            v1 = v + exact * dt
            squared = exact * exact / (2 * J)
            up = v1 + (squared if exact > 0.0 else 0.0)  # peak velocity braking upwards
            down = (squared if exact < 0.0 else 0.0) - v1  # and downwards
            if not (abs(exact - a) <= J * dt and abs(exact) <= A and up <= V and down <= V):
                return False
            high, low = x, x  # plus / minus _braking_distance, written out
            if up > 0.0:
                ramp = exact + A
                high += up * ((ramp if ramp > 0.0 else 0.0) / J) + up * up / (2 * A)
            if down > 0.0:
                ramp = A - exact
                low -= down * ((ramp if ramp > 0.0 else 0.0) / J) + down * down / (2 * A)
            shrunk = reach_hi if reach_hi < wall_hi else wall_hi  # as _shrink_walls
            wall_hi = shrunk if shrunk > hi else hi
            shrunk = reach_lo if reach_lo > wall_lo else wall_lo
            wall_lo = shrunk if shrunk < lo else lo
            if not (high <= wall_hi and low >= wall_lo):
                return False
            moved.append((v1, exact, high, low, wall_hi, wall_lo))
        v1, exact, high, low, wall_hi, wall_lo = (np.array(x) for x in zip(*moved))
        self._q, self._v, self._a, self._reach = target.copy(), v1, exact, (high, low)
        self._wall_hi, self._wall_lo = wall_hi, wall_lo
        return True

    def _step(self, target: np.ndarray, target_velocity: np.ndarray) -> bool:
        """Advance (q, v, a) towards target (moving at target_velocity); True if the target
        could not be met exactly. Walls: `_shrink_walls` ran this tick."""
        q, v, a, dt, A, J, V = self._q, self._v, self._a, self.dt, self._A, self._J, self._V

        def high(a1):
            v1 = v + a1 * dt
            return reach_high(q + v1 * dt, v1, a1, A, J)

        def low(a1):
            v1 = v + a1 * dt
            return reach_low(q + v1 * dt, v1, a1, A, J)

        box_lo, box_hi = np.maximum(a - J * dt, -A), np.minimum(a + J * dt, A)
        a_max = np.minimum(box_hi, _peak_velocity_inverse(V - v, dt, J))
        a_min = np.maximum(box_lo, -_peak_velocity_inverse(V + v, dt, J))
        exact = ((target - q) / dt - v) / dt
        a_max = _largest_below(high, self._wall_hi, box_lo, a_max)
        a_min = -_largest_below(lambda x: -low(-x), -self._wall_lo, -box_hi, -a_min)
        conflict = a_min > a_max  # cannot happen from a certified state; brake if it does
        if np.any(conflict):
            braking = np.where(v >= 0, box_lo, box_hi)
            a_min, a_max = np.where(conflict, braking, a_min), np.where(conflict, braking, a_max)

        feasible = (exact >= a_min) & (exact <= a_max)
        a1 = exact
        if not feasible.all():
            # otherwise approach the target as fast as the limits allow, without overshoot
            # relative to its motion: where the error would stop, braking from a1 at once.
            # Downward joints are mirrored, so one bisection serves both directions.
            sign = np.where(target >= q, 1.0, -1.0)
            qs, vs, ts, vts = sign * q, sign * v, sign * target, sign * target_velocity

            def error_reach(a1):
                v1 = vs + a1 * dt
                return reach_high(qs + v1 * dt - ts, v1 - vts, a1, A, J)
            lo, hi = np.where(sign > 0, a_min, -a_max), np.where(sign > 0, a_max, -a_min)
            approach = sign * _largest_below(error_reach, np.zeros_like(q), lo, hi)
            a1 = np.where(feasible, exact, approach)
        v1 = v + a1 * dt
        self._q, self._v, self._a = q + v1 * dt, v1, a1
        self._q = np.where(feasible, target, self._q)  # exact where feasible (no rounding)
        return not feasible.all()


def _peak_velocity_inverse(c: np.ndarray, dt: float, J: np.ndarray) -> np.ndarray:
    """Largest a' with a' dt + max(a', 0)^2 / 2J <= c (the velocity certificate)."""
    return np.where(c >= 0, J * (np.sqrt(dt * dt + 2 * np.maximum(c, 0.0) / J) - dt), c / dt)


def _largest_below(f, bound: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per joint, the largest x in [lo, hi] with f(x) <= bound, f increasing; lo if none."""
    hi = np.maximum(hi, lo)
    ok_hi = f(hi) <= bound
    if ok_hi.all():
        return hi
    need = ~ok_hi & (f(lo) <= bound)
    left, right = lo.copy(), hi.copy()
    if need.any():
        for _ in range(BISECTION_STEPS):
            mid = 0.5 * (left + right)
            good = f(mid) <= bound
            left = np.where(good, mid, left)
            right = np.where(good, right, mid)
    return np.where(ok_hi, hi, left)
