"""The safety filter never lets a setpoint leave the limits, whatever the policy outputs."""
import numpy as np
import pytest

from sfp_ros.core.safety import SafetyFilter, SafetyLimits
from sim_bridge.fr3_spec import DDQ_MAX, DQ_MAX, Q_MAX, Q_MIN, START_POSE


def _filter(dt=0.1):
    limits = SafetyLimits(Q_MIN, Q_MAX, DQ_MAX, DDQ_MAX, position_margin=0.05,
                          velocity_scale=0.8, acceleration_scale=0.8)
    f = SafetyFilter(limits, dt)
    f.reset(np.concatenate([START_POSE, [1.0]]))
    return f


def test_random_garbage_never_crosses_position_velocity_or_acceleration_limits():
    rng = np.random.default_rng(0)
    f, dt = _filter(), 0.1
    out = [np.concatenate([START_POSE, [1.0]])]
    for _ in range(2000):
        out.append(f(rng.uniform(-6, 6, 8)).setpoint)
    q = np.array(out)[:, :7]
    assert np.all(q >= Q_MIN + 0.05 - 1e-12) and np.all(q <= Q_MAX - 0.05 + 1e-12)
    velocity = np.diff(q, axis=0) / dt
    assert np.all(np.abs(velocity) <= 0.8 * DQ_MAX + 1e-9)
    acceleration = np.diff(velocity, axis=0) / dt
    assert np.all(np.abs(acceleration) <= 0.8 * DDQ_MAX + 1e-6)
    assert np.all((np.array(out)[:, 7] >= 0) & (np.array(out)[:, 7] <= 1))


def test_feasible_setpoints_pass_unchanged():
    f = _filter()
    target = np.concatenate([START_POSE + 0.005, [0.5]])
    result = f(target)
    assert result.clipped == "" and np.allclose(result.setpoint, target)


@pytest.mark.parametrize("bad", [np.full(8, np.nan), np.zeros(7)])
def test_non_finite_or_wrong_size_is_an_error_not_a_motion(bad):
    with pytest.raises(ValueError):
        _filter()(bad)


def test_limits_are_validated():
    with pytest.raises(ValueError, match="velocity_scale"):
        SafetyLimits(Q_MIN, Q_MAX, DQ_MAX, DDQ_MAX, velocity_scale=1.5)
    with pytest.raises(ValueError, match="margin"):
        SafetyLimits(Q_MIN, Q_MAX, DQ_MAX, DDQ_MAX, position_margin=2.0)
