"""The deadline loop's time grid on a simulated clock (no wall-clock timing here)."""
import pytest

from sfp_ros.control.deadline import DeadlineLoop


class FakeTime:
    def __init__(self):
        self.t = 10.0

    def clock(self):
        return self.t

    def sleep(self, s):
        self.t += s


def _run(costs, period=0.01):
    """Ticks whose bodies take costs[i] seconds; returns the start times and the loop."""
    fake, starts = FakeTime(), []

    def tick():
        starts.append(fake.t)
        fake.t += costs[len(starts) - 1]
        if len(starts) == len(costs):
            loop.stop()
    loop = DeadlineLoop(period, tick, clock=fake.clock)
    loop.run(fake.sleep)
    return starts, loop


def test_ticks_start_on_the_absolute_grid_whatever_each_tick_costs():
    """Cheap and expensive (but in-budget) ticks alike: tick n starts at t0 + n * period,
    no drift accumulates (an rclpy timer re-arming from its callback would drift)."""
    starts, loop = _run([0.001, 0.009, 0.0005, 0.0099] * 25)
    for n, start in enumerate(starts, 1):
        assert start == pytest.approx(10.0 + n * 0.01, abs=1e-9)
    assert loop.stats.missed == 0 and loop.stats.ticks == 100
    assert max(loop.stats.lateness) < 1e-9


def test_an_overrun_skips_the_deadlines_it_covered_and_counts_them():
    """A 25 ms tick at 100 Hz ending at 10.045: the deadline 10.03 is skipped (missed), the
    tick due at 10.04 runs at once, 5 ms late, and the grid is kept after it."""
    starts, loop = _run([0.001, 0.025, 0.001, 0.001])
    assert starts[:2] == pytest.approx([10.01, 10.02])
    assert starts[2] == pytest.approx(10.045, abs=1e-9)
    assert starts[3] == pytest.approx(10.05, abs=1e-9)
    assert loop.stats.missed == 1 and loop.stats.ticks == 4
    assert list(loop.stats.lateness)[2] == pytest.approx(0.005, abs=1e-9)


def test_a_bad_period_is_refused():
    with pytest.raises(ValueError, match="period"):
        DeadlineLoop(0.0, lambda: None)


def test_spinning_wakes_on_time_where_the_sleep_would_not():
    """A sleep that overshoots by 0.3 ms (as on a loaded VM): without spin every tick
    starts 0.3 ms late; with a 0.5 ms spin window the loop sleeps only until the window
    and busy-waits the rest, on time."""
    for spin, lateness in ((0.0, 0.0003), (0.0005, 0.0)):
        fake, starts = FakeTime(), []

        def late_sleep(s):
            fake.t += s + 0.0003

        def clock():
            fake.t += 1e-6  # reading the clock takes a moment (the busy-wait advances)
            return fake.t

        def tick():
            starts.append(fake.t)
            if len(starts) == 20:
                loop.stop()
        loop = DeadlineLoop(0.001, tick, spin=spin, clock=clock)
        loop.run(late_sleep)
        late = list(loop.stats.lateness)
        assert max(late) == pytest.approx(lateness, abs=2e-6), (spin, max(late))
        assert loop.stats.missed == 0


def test_messages_are_handled_between_ticks_even_when_the_gap_is_all_spin_window():
    """A 0.8 ms tick at 1 kHz with a 0.5 ms spin window: the 0.2 ms left between ticks is
    inside the window, yet idle(0) runs once per tick (policy_node's messages would
    otherwise never be read: its joint states went stale at 1 kHz)."""
    fake, idles = FakeTime(), []

    def clock():
        fake.t += 1e-6
        return fake.t

    def idle(timeout):
        idles.append(timeout)
        fake.t += timeout

    def tick():
        fake.t += 0.0008
        if loop.stats.ticks == 50:
            loop.stop()
    loop = DeadlineLoop(0.001, tick, spin=0.0005, clock=clock)
    loop.run(idle)
    assert len(idles) >= 49 and loop.stats.missed == 0


def test_a_tick_after_an_overrun_reads_the_messages_that_waited_first():
    """A 250 ms tick at 10 Hz (DP-DDPM planning its chunk): before the overdue tick runs,
    idle(0) hands the messages that queued meanwhile to their callbacks, or the tick
    would find its inputs 250 ms old and hold (DP-DDPM held 52 times in 50 pick_lift
    episodes over DDS for that)."""
    fake, events = FakeTime(), []

    def idle(timeout):
        events.append(("idle", timeout))
        fake.t += timeout

    def tick():
        events.append(("tick", fake.t))
        fake.t += 0.25 if loop.stats.ticks == 2 else 0.001
        if loop.stats.ticks == 4:
            loop.stop()
    loop = DeadlineLoop(0.1, tick, clock=fake.clock)
    loop.run(idle)
    ticks = [i for i, (kind, _) in enumerate(events) if kind == "tick"]
    assert loop.stats.missed == 1  # the deadline the long tick covered (10.3)
    assert events[ticks[2] - 1] == ("idle", 0.0)  # messages first, at once
    assert events[ticks[2]][1] == pytest.approx(10.45, abs=1e-9)  # then the tick, not later
