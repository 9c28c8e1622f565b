"""Figures of a setpoint stream: timing (missed ticks, jitter), smoothness, chunk boundaries.

Plain functions of arrays, shared by the performance benchmark and its tests.
"""
from __future__ import annotations

import numpy as np

from sfp_ros.robot.fr3 import DDDQ_MAX, DDQ_MAX, DQ_MAX
from sim_bridge.core.reflex import INTERFACE_KINDS, ReflexMonitor


def timing(stamps: np.ndarray, period: float) -> dict[str, float]:
    """Publish stamps (s) of consecutive setpoints at a nominal period: a missed tick is an
    interval over 1.5 periods (counted once per period it covers); jitter is
    |interval - period|; published_fraction: setpoints over the ticks from the first to the
    last (not over the time the listener listened, which a late wake-up stretches)."""
    stamps = np.sort(np.asarray(stamps, dtype=np.float64))
    intervals = np.diff(stamps)
    if intervals.size == 0:
        raise ValueError("need at least two stamps")
    long = intervals > 1.5 * period
    missed = int(np.sum(np.round(intervals[long] / period) - 1))
    jitter = np.abs(intervals - period) * 1e3
    out = {"setpoints": int(stamps.size), "missed": missed,
           "missed_fraction": missed / max(1, stamps.size + missed),
           "jitter_ms_p50": float(np.percentile(jitter, 50)),
           "jitter_ms_p99": float(np.percentile(jitter, 99)),
           "interval_ms_max": float(intervals.max() * 1e3),
           "published_fraction": stamps.size / (round((stamps[-1] - stamps[0]) / period) + 1)}
    return out


def derivatives(q: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """Per-tick velocity, acceleration and jerk (finite differences), max over joints."""
    q = np.asarray(q, dtype=np.float64)
    v = np.diff(q, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    j = np.diff(a, axis=0) / dt
    return {"velocity": np.abs(v).max(axis=1), "acceleration": np.abs(a).max(axis=1),
            "jerk": np.abs(j).max(axis=1)}


def measured_smoothness(q: np.ndarray, stamps: np.ndarray) -> dict[str, float]:
    """smoothness of a measured state stream (e.g. /joint_states): consecutive messages
    are one state period apart (the rate the driver samples at: their median stamp
    interval), since their stamps carry when they were published, a few ms of jitter that
    a second difference would turn into noise."""
    period = float(np.median(np.diff(np.asarray(stamps, dtype=np.float64))))
    return smoothness(q, period)


def smoothness(q: np.ndarray, dt: float) -> dict[str, float]:
    """p50 / p99 / max of |velocity|, |acceleration|, |jerk| (rad/s^n), and the maxima as
    fractions of the FR3's limits."""
    d = derivatives(q, dt)
    out: dict[str, float] = {}
    for name, limit in (("velocity", DQ_MAX.min()), ("acceleration", DDQ_MAX.min()),
                        ("jerk", float(np.min(DDDQ_MAX)))):
        values = d[name]
        out[f"{name}_p50"] = float(np.percentile(values, 50))
        out[f"{name}_p99"] = float(np.percentile(values, 99))
        out[f"{name}_max"] = float(values.max())
        out[f"{name}_max_of_limit"] = float(values.max() / limit)
    return out


def servo_stream(q: np.ndarray, rate: float, servo_hz: float = 1000.0) -> np.ndarray:
    """A setpoint stream at ``rate`` as a position controller executes it at the servo rate:
    linearly interpolated between setpoints (each reached one period after the previous)."""
    q = np.asarray(q, dtype=np.float64)
    per = servo_hz / rate
    if abs(per - round(per)) > 1e-9 or per < 1:
        raise ValueError(f"servo rate {servo_hz} must be an integer multiple of {rate}")
    t = np.arange(len(q))
    fine = np.arange(0, len(q) - 1 + 1e-9, 1.0 / round(per))
    return np.stack([np.interp(fine, t, q[:, i]) for i in range(q.shape[1])], axis=1)


def reflexes(q_servo: np.ndarray, servo_hz: float = 1000.0) -> dict[str, int]:
    """Would-be reflexes of a servo-rate position reference (the bridge's position-interface
    checks: position, velocity, acceleration and jerk of the commanded stream)."""
    monitor = ReflexMonitor()
    monitor.reset(q_servo[0])
    for q in q_servo[1:]:
        monitor.check(q, 1.0 / servo_hz, INTERFACE_KINDS["position"])
    return {"total": monitor.total, **dict(monitor.counts)}


def boundary_steps(q: np.ndarray, steps_per_chunk: int, first: int = 0) -> dict[str, float]:
    """Setpoint steps (max over joints, rad) into the first tick of each chunk vs inside a
    chunk; tick i (from ``first``, the first tick of a chunk) starts a chunk when
    i % steps_per_chunk == 0."""
    step = np.abs(np.diff(np.asarray(q, dtype=np.float64), axis=0)).max(axis=1)
    index = np.arange(1, len(q)) - first  # the tick each step leads into
    at_boundary = (index > 0) & (index % steps_per_chunk == 0)
    inside = (index > 0) & ~at_boundary
    b, c = step[at_boundary], step[inside]
    if b.size == 0 or c.size == 0:
        raise ValueError("stream too short for a chunk boundary")
    return {"boundary_median": float(np.median(b)), "boundary_p90": float(np.percentile(b, 90)),
            "in_chunk_median": float(np.median(c)), "ratio": float(np.median(b) / np.median(c)),
            "boundaries": int(b.size)}


def phase_curvature(q: np.ndarray, steps_per_chunk: int, substeps: int = 1, first: int = 0
                    ) -> dict[str, float]:
    """Chunk-boundary kinks: the mean |Δ²q| (max over joints, rad) of the setpoints by
    their phase in the chunk. A boundary (the first tick b of a chunk, b - first a multiple
    of steps_per_chunk) bends the stream at b - 1 and b: "boundary" is the larger of those
    two phases' means. "other" is the mean over the same two phases of every other demo
    step in the chunk (with substeps > 1 the flow bends at every demo-step knot of the
    piecewise-linear trajectories it learned, chunk boundary or not), so ratio says how
    much more a chunk boundary bends the stream than a demo step inside a chunk does."""
    q = np.asarray(q, dtype=np.float64)
    demo_steps = steps_per_chunk // substeps
    if steps_per_chunk % substeps or demo_steps < 3:
        raise ValueError("need a whole number of demo steps a chunk, at least 3")
    bend = np.abs(q[2:] - 2.0 * q[1:-1] + q[:-2]).max(axis=1)  # centred on ticks 1..n-2
    phase = (np.arange(1, len(q) - 1) - first) % steps_per_chunk
    if len(bend) < 2 * steps_per_chunk:
        raise ValueError("stream too short: need two chunks")
    means = np.array([bend[phase == p].mean() for p in range(steps_per_chunk)])
    knots = np.arange(1, demo_steps) * substeps  # first ticks of the chunk's demo steps
    boundary = max(means[steps_per_chunk - 1], means[0])
    other = float(np.mean([max(means[k - 1], means[k]) for k in knots])) \
        if substeps > 1 else float(means[1:steps_per_chunk - 1].mean())
    return {"boundary": float(boundary), "other": other, "ratio": float(boundary / other),
            "worst_phase_ratio": float(means.max() / means.mean())}
