"""Ticks between Euler steps (sfp_ros.core.spline): a C2 spline that stays at the Euler
solution, begins and ends exactly at the chunk's steps, one forward per step."""
import numpy as np
import pytest
import torch

from sfp_ros.core.spline import SplineStream, euler_substeps


def _euler(velocity, x0, dt):
    """Euler steps of dx/dt = velocity(x, t) and a counter of calls (forwards)."""
    state = {"x": torch.tensor([[x0]], dtype=torch.float64), "calls": 0}

    def step():
        state["x"] = state["x"] + velocity(state["x"], state["calls"] * dt) * dt
        state["calls"] += 1
        return state["x"]
    return step, state


def test_euler_substeps_divide_the_ticks_and_stay_at_most_ten():
    assert [euler_substeps(n) for n in (1, 5, 10, 20, 30, 50, 100, 15, 7)] == \
        [1, 5, 10, 10, 10, 10, 10, 5, 7]
    assert [euler_substeps(n, 1) for n in (1, 10, 100)] == [1, 1, 1]
    assert [euler_substeps(n, 4) for n in (10, 12, 7)] == [2, 4, 1]
    for most in (0, 11):
        with pytest.raises(ValueError, match="1..10"):
            euler_substeps(10, most)


def field(x, t):
    return np.sin(4 * t) - x  # bends both ways: acceleration changes sign


@pytest.mark.parametrize("ticks", [2, 4, 10])
def test_the_stream_follows_the_euler_steps_with_continuous_acceleration(ticks):
    steps, dt = 40, 0.05
    reference, _ = _euler(field, 0.2, dt)
    nodes = np.array([0.2] + [float(reference()) for _ in range(steps)])
    step, state = _euler(field, 0.2, dt)
    stream = SplineStream(step, torch.tensor([[0.2]], dtype=torch.float64), ticks, steps)
    out = np.concatenate([[0.2], [float(stream()) for _ in range(steps * ticks)]])
    assert state["calls"] == steps  # one forward per Euler step, none per tick
    assert out[-1] == nodes[-1]  # ends exactly at the last Euler step
    curvature = np.abs(np.diff(nodes, 2)).max()
    assert np.abs(out[::ticks] - nodes).max() <= curvature / 6 + 1e-12  # h^2 |a''| / 6
    # the start's velocity is the flow's there (to the curvature of one tick)
    assert abs((out[1] - out[0]) * ticks - (nodes[1] - nodes[0])) <= curvature / ticks
    # acceleration continuous: inside, the jerk is the steps' own third difference (the
    # first and last Euler steps ramp the acceleration in and out)
    inner = out[2 * ticks:-2 * ticks]
    assert np.abs(np.diff(inner, 3)).max() * ticks ** 3 <= \
        1.01 * np.abs(np.diff(nodes, 3)).max() + 1e-12
    # a corner per Euler step (linear ticks between them) would show as jerk spikes
    linear = np.interp(np.arange(steps * ticks + 1) / ticks, np.arange(steps + 1), nodes)
    assert np.abs(np.diff(linear[2 * ticks:-2 * ticks], 3)).max() > \
        5 * np.abs(np.diff(inner, 3)).max()


def test_the_stream_refuses_to_run_past_its_steps():
    step, _ = _euler(lambda x, t: x, 1.0, 0.1)
    stream = SplineStream(step, torch.ones((1, 1), dtype=torch.float64), 2, 2)
    for _ in range(4):
        stream()
    with pytest.raises(RuntimeError, match="used up"):
        stream()


@pytest.mark.parametrize("deferred", [False, True])
def test_rows_are_the_calls_mapped_a_segment_at_a_time(deferred):
    """row() gives what ``rows`` maps each call's action to (a control loop's setpoints),
    the last Euler step exactly included, with the prefetched segments too."""
    steps, ticks = 12, 10

    def rows(values):
        return (3.0 * values[:, 0] - 1.0).numpy()
    runs = []
    for read in ("call", "row"):
        step, state = _euler(field, 0.2, 0.05)
        stream = SplineStream(step, torch.tensor([[0.2]], dtype=torch.float64), ticks, steps,
                              deferred=deferred, rows=rows)
        out = []
        for _ in range(steps * ticks):
            out.append(rows(stream()[None])[0] if read == "call" else stream.row())
            stream.prefetch()
        runs.append((np.array(out), state["calls"]))
    (called, forwards), (read, row_forwards) = runs
    assert forwards == row_forwards == steps
    np.testing.assert_array_equal(read, called)
    assert read[-1, 0] == 3.0 * float(state["x"]) - 1.0  # the last Euler step, exactly
    assert np.ptp(read) > 0.1  # the stream moved
