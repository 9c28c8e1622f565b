"""The safety filter keeps the FR3's hard limits from any start, for any targets and rates.

Property-based: hypothesis draws the rate (10 Hz - 1 kHz), the limit scales, the margin, the
start (anywhere inside the hard limits, the margin band and the exact bounds included) and the
target pattern; each example runs a batch of CASES independent arms at once (the filter is
vectorised over joints), so the suite checks >= 10 000 cases in seconds.
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sfp_ros.core.safety import SafetyFilter, SafetyLimits
from sfp_ros.robot.fr3 import DDDQ_MAX, DDQ_MAX, DQ_MAX, Q_MAX, Q_MIN, START_POSE

CASES = 100  # arms per hypothesis example
EXAMPLES = 100  # -> 10 000 cases
STEPS = 120
REL = 1e-6  # float rounding of triple finite differences at 1 kHz
OVERSHOOT = 5e-3  # rad past a static target where the limits cut in (the last exact step)


def _limits(cases, margin=0.05, scales=(0.8, 0.8, 0.8)):
    tile = lambda x: np.tile(x, cases)  # noqa: E731
    return SafetyLimits(tile(Q_MIN), tile(Q_MAX), tile(DQ_MAX), tile(DDQ_MAX), tile(DDDQ_MAX),
                        margin, *scales)


def _run(limits, rate, start, targets):
    """Outputs (steps + 1, n) from start at rest, and the filter."""
    f = SafetyFilter(limits, 1.0 / rate)
    f.reset(np.concatenate([start, [1.0]]))
    out = [start]
    for target in targets:
        out.append(f(np.concatenate([target, [0.5]])).setpoint[:-1])
    return np.array(out), f


def _derivatives(q, rate):
    """Finite differences as the robot checks them; the start is at rest."""
    v = np.diff(q, axis=0, prepend=q[:1]) * rate
    a = np.diff(v, axis=0, prepend=v[:1]) * rate
    j = np.diff(a, axis=0, prepend=a[:1]) * rate
    return v, a, j


def _assert_invariants(q, rate, limits):
    v, a, j = _derivatives(q, rate)
    assert np.all(q >= limits.q_min) and np.all(q <= limits.q_max), "left the hard limits"
    ratios = {"velocity": np.abs(v) / (limits.dq_max * limits.velocity_scale),
              "acceleration": np.abs(a) / (limits.ddq_max * limits.acceleration_scale),
              "jerk": np.abs(j) / (limits.dddq_max * limits.jerk_scale)}
    for name, ratio in ratios.items():
        assert ratio.max() <= 1 + REL, f"{name} {ratio.max():.6f} x its limit"


def _targets(rng, kind, start, steps):
    n = start.shape[0]
    if kind == "garbage":
        return rng.uniform(-6, 6, (steps, n))
    if kind == "steps":
        return np.repeat(rng.uniform(-6, 6, (steps // 10 + 1, n)), 10, axis=0)[:steps]
    if kind == "hold_start":
        return np.tile(start, (steps, 1))
    if kind == "bang_bang":  # alternate between the hard limits every few ticks
        period = rng.integers(1, 8)
        flip = (np.arange(steps)[:, None] // period) % 2 == 0
        return np.where(flip, np.tile(Q_MAX + 1, n // 7), np.tile(Q_MIN - 1, n // 7))
    return start + np.cumsum(rng.normal(0, 0.05, (steps, n)), axis=0)  # random walk


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(rate=st.floats(10.0, 1000.0), margin=st.sampled_from([0.0, 0.05, 0.1, 0.3]),
       scales=st.tuples(*[st.floats(0.05, 1.0)] * 3),
       start_mode=st.sampled_from(["anywhere", "band", "bounds"]),
       kind=st.sampled_from(["garbage", "steps", "hold_start", "bang_bang", "walk"]),
       seed=st.integers(0, 2 ** 32 - 1))
def test_outputs_keep_every_hard_limit_from_any_start_for_any_targets(
        rate, margin, scales, start_mode, kind, seed):
    rng = np.random.default_rng(seed)
    limits = _limits(CASES, margin, scales)
    lo, hi = limits.q_min, limits.q_max
    if start_mode == "anywhere":
        start = rng.uniform(lo, hi)
    elif start_mode == "band":  # between the hard limit and the margin
        side = rng.random(lo.shape) < 0.5
        depth = rng.uniform(0, max(margin, 1e-3), lo.shape)
        start = np.where(side, hi - depth, lo + depth)
    else:
        start = np.where(rng.random(lo.shape) < 0.5, hi, lo)
    q, _ = _run(limits, rate, start, _targets(rng, kind, start, STEPS))
    _assert_invariants(q, rate, limits)


@settings(max_examples=30, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(rate=st.floats(10.0, 1000.0),
       kind=st.sampled_from(["garbage", "steps", "hold_start", "bang_bang", "walk"]),
       seed=st.integers(0, 2 ** 32 - 1))
def test_the_reach_kept_from_a_feasible_tick_gives_the_walls_recomputed_from_the_state(
        rate, kind, seed):
    """The fast path keeps the stopping reach of the state it moved to for the next tick's
    walls (two reach evaluations a feasible tick instead of four): the outputs are
    bit-identical to a filter that recomputes the walls from its state every tick."""
    rng = np.random.default_rng(seed)
    limits = _limits(CASES)
    start = rng.uniform(limits.q_min, limits.q_max)
    targets = _targets(rng, kind, start, STEPS)
    kept, fresh = SafetyFilter(limits, 1.0 / rate), SafetyFilter(limits, 1.0 / rate)
    for f in (kept, fresh):
        f.reset(np.concatenate([start, [1.0]]))
    for i, target in enumerate(targets):
        fresh._reach = None  # recomputed from (q, v, a), as before the fast path kept it
        setpoint = np.concatenate([target, [0.5]])
        braking = i > STEPS - 20  # the last ticks brake: the hold's path
        a, b = (kept.brake(), fresh.brake()) if braking else (kept(setpoint), fresh(setpoint))
        assert np.array_equal(a.setpoint, b.setpoint) and a.clipped == b.clipped, i


@pytest.mark.parametrize("rate", [10.0, 100.0, 1000.0])
@pytest.mark.parametrize("margin,scale", [(0.1, 0.5), (0.05, 0.8)])  # fr3_real / sim yaml
def test_a_start_inside_the_margin_band_glides_back_without_a_jump(rate, margin, scale):
    """Regression (issue 9, defect 1): joint 4 resting at -0.16 rad (hard limit -0.1518) used
    to jump into the band and swing by up to 2.8 rad at 9.2 rad/s."""
    start = START_POSE.copy()
    start[3] = -0.16
    limits = _limits(1, margin, (scale, scale, 0.8))
    q, f = _run(limits, rate, start, np.tile(start, (int(3 * rate), 1)))
    _assert_invariants(q, rate, limits)
    band_edge = Q_MAX[3] - margin
    swing = q[:, 3].max() - q[:, 3].min()
    assert start[3] - band_edge <= swing <= start[3] - band_edge + OVERSHOOT  # no swing
    assert q[:, 3].max() <= start[3] + 1e-12  # never further out than it started
    assert q[-1, 3] == pytest.approx(band_edge, abs=1e-6) and f.at_rest
    assert abs(q[1, 3] - q[0, 3]) <= scale * 10.0 / rate ** 2 + 1e-12  # at most A dt^2


def test_feasible_setpoints_pass_unchanged():
    limits = _limits(1)
    rate = 100.0
    t = np.arange(1, 301) / rate
    smooth = START_POSE + 0.2 * (1 - np.cos(t))[:, None] * np.ones(7)  # from rest, smooth
    q, f = _run(limits, rate, START_POSE, smooth)
    assert np.abs(q[1:] - smooth).max() < 1e-12
    result = f(np.concatenate([smooth[-1] + 0.2 * np.sin(3.0) / rate, [0.3]]))
    assert result.clipped == "" and result.setpoint[7] == 0.3


def test_infeasible_targets_are_reported_and_approached_without_overshoot():
    limits = _limits(1)
    rate = 1000.0
    target = START_POSE + 0.3
    q, f = _run(limits, rate, START_POSE, np.tile(target, (2000, 1)))
    assert f(np.concatenate([target, [1.0]])).clipped == ""  # arrived: exact again
    assert np.abs(q[-1] - target).max() < 1e-9
    assert np.all(q <= target + OVERSHOOT)  # a near time-optimal approach
    first = SafetyFilter(limits, 1 / rate)
    first.reset(np.concatenate([START_POSE, [1.0]]))
    assert first(np.concatenate([target, [1.0]])).clipped == "dynamics"


@pytest.mark.parametrize("rate", [100.0, 1000.0])
def test_a_moving_stream_the_joint_fell_behind_is_rejoined_and_then_passed_exactly(rate):
    """The stream is already moving (0.6 rad/s) when the filter starts at rest, as after a
    re-arm or at a chunk's velocity step: the joint catches up within the limits and then
    follows exactly. Judged against a static target it was chased with full braking every
    tick at 1 kHz and never rejoined (1998 of 1998 ticks clipped, 0.02 rad behind)."""
    dt = 1.0 / rate
    t = np.arange(0.0, 3.0, dt)
    stream = np.tile(np.r_[START_POSE, 1.0], (len(t), 1))
    stream[:, 0] += 0.3 * np.sin(2.0 * t)
    f = SafetyFilter(_limits(1), dt)
    f.reset(stream[0])
    clipped = np.array([bool(f(x).clipped) for x in stream[1:]])
    rejoined = np.flatnonzero(clipped).max() * dt
    assert rejoined < 0.5, rejoined
    np.testing.assert_array_equal(f.setpoint, stream[-1])


def test_brake_stops_a_moving_arm_within_the_limits():
    limits = _limits(1)
    rate = 500.0
    targets = START_POSE + np.arange(1, 201)[:, None] / rate * np.full(7, 1.5)  # ramp up
    q, f = _run(limits, rate, START_POSE, targets)
    assert np.abs(f.velocity).max() > 1.0
    out = [q[-1]]
    for _ in range(int(rate)):
        out.append(f.brake().setpoint[:7])
        if f.at_rest:
            break
    assert f.at_rest, "braking did not stop within 1 s"
    _assert_invariants(np.vstack([q, out[1:]]), rate, limits)


@pytest.mark.parametrize("bad", [np.full(8, np.nan), np.zeros(7), np.r_[np.zeros(7), np.inf]])
def test_non_finite_or_wrong_size_is_an_error_not_a_motion(bad):
    f = SafetyFilter(_limits(1), 0.1)
    f.reset(np.concatenate([START_POSE, [1.0]]))
    with pytest.raises(ValueError):
        f(bad)
    assert np.array_equal(f.setpoint[:7], START_POSE)


def test_limits_are_validated():
    with pytest.raises(ValueError, match="velocity_scale"):
        _limits(1, 0.05, (1.5, 0.8, 0.8))
    with pytest.raises(ValueError, match="margin"):
        _limits(1, 2.0)
    with pytest.raises(ValueError, match="dt"):
        SafetyFilter(_limits(1), 0.0)
