"""The benchmark's stream figures on streams whose answers are known."""
import numpy as np
import pytest

from sfp_ros.evaluation.stream_metrics import (boundary_steps, phase_curvature, reflexes,
                                               servo_stream, smoothness, timing)
from sfp_ros.robot.fr3 import START_POSE


def test_timing_counts_each_period_a_gap_covers_and_the_jitter():
    stamps = list(np.arange(100) * 0.01)
    del stamps[50:52]  # two ticks lost: one 30 ms interval
    stamps[10] += 0.0004  # one late tick: jitter 0.4 ms on two intervals
    t = timing(np.array(stamps), 0.01)
    assert t["missed"] == 2 and t["setpoints"] == 98
    # of the ticks between the first setpoint and the last: however long the listener
    # listened around them (a sleep that overran read 100.8% published)
    assert t["published_fraction"] == pytest.approx(0.98)
    assert t["interval_ms_max"] == pytest.approx(30.0)
    assert t["jitter_ms_p50"] == pytest.approx(0.0, abs=1e-9)


def test_a_stream_linear_between_10_hz_points_reflexes_where_a_substepped_one_does_not():
    """The same smooth motion (a 0.5 rad cosine over 1 s on joint 1), once sampled at
    1 kHz, once at 10 Hz and linearly interpolated: the interpolated one has a velocity
    kink at every 10 Hz point, i.e. acceleration / jerk spikes at the servo rate."""
    t = np.arange(0, 1.0 + 1e-9, 0.001)
    q = np.tile(START_POSE, (len(t), 1))
    q[:, 0] += 0.25 * (1 - np.cos(np.pi * t))
    coarse = servo_stream(q[::100], 10.0)
    np.testing.assert_allclose(coarse[::100], q[::100])
    assert reflexes(q)["total"] == 0
    kinked = reflexes(coarse)
    assert kinked.get("jerk_discontinuity", 0) >= 5
    assert smoothness(coarse, 0.001)["jerk_max"] > 100 * smoothness(q, 0.001)["jerk_max"]


def test_boundary_steps_find_the_step_at_every_chunk_start():
    q = np.tile(START_POSE, (41, 1))
    steps = np.full(40, 0.001)
    steps[7::8] = 0.006  # into ticks 8, 16, 24, 32, 40
    q[1:, 0] += np.cumsum(steps)
    b = boundary_steps(q, 8)
    assert b["boundaries"] == 5
    assert b["boundary_median"] == pytest.approx(0.006)
    assert b["in_chunk_median"] == pytest.approx(0.001)
    assert b["ratio"] == pytest.approx(6.0)


@pytest.mark.parametrize("substeps", [1, 10])
def test_phase_curvature_finds_a_kink_at_chunk_boundaries_not_at_demo_steps(substeps):
    """A stream that bends by 0.004 rad at every demo step and by 0.012 at every chunk
    boundary (8 demo steps a chunk): the boundary bends 3x what a demo step does; the same
    stream without the extra bend at boundaries reads 1."""
    chunk = 8 * substeps
    ticks = 10 * chunk + 2
    bends = np.zeros(ticks)
    bends[::substeps] = 0.004  # the velocity changes into every demo step's first tick
    kinked = bends.copy()
    kinked[chunk::chunk] = 0.012
    signs = np.where(np.arange(ticks) % (2 * substeps) == 0, 1, -1)  # alternate, stay small
    streams = {}
    for name, b in (("even", bends), ("kinked", kinked)):
        v = 0.01 + np.cumsum(signs * b)
        q = np.tile(START_POSE, (ticks, 1))
        q[1:, 2] += np.cumsum(v[:-1])
        streams[name] = phase_curvature(q, chunk, substeps)
    assert streams["kinked"]["ratio"] == pytest.approx(3.0, rel=0.05)
    assert streams["even"]["ratio"] == pytest.approx(1.0, rel=0.05)
    with pytest.raises(ValueError, match="two chunks"):
        phase_curvature(np.zeros((chunk, 7)), chunk, substeps)
