"""sim_bridge.core.pacing: a command's bridge time is when DDS received it, on the paced clock."""
import math

import pytest

from sim_bridge.core.pacing import Pacing


def test_a_command_arrives_at_its_receipt_not_when_its_callback_ran():
    pacing = Pacing(wall0=100.0, sim0=5.0, rate=1.0)
    # read 3 ms after DDS received it (the loop was stepping physics meanwhile)
    assert pacing.arrival(received=1999.997, wall=100.5, system=2000.0) == \
        pytest.approx(5.497)
    # a receipt stamp ahead of the system clock read after it: now, never in the future
    assert pacing.arrival(received=2000.002, wall=100.5, system=2000.0) == \
        pytest.approx(5.5)


def test_faster_than_real_time_scales_the_receipt_and_unpaced_takes_it_next_step():
    assert Pacing(100.0, 5.0, 2.0).arrival(1999.997, 100.5, 2000.0) == pytest.approx(5.994)
    assert Pacing(100.0, 5.0, 0.0).arrival(1999.997, 100.5, 2000.0) == -math.inf
    assert Pacing(100.0, 5.0, 2.0).wall_time(5.994) == pytest.approx(100.497)


def test_a_simulation_behind_the_wall_clock_says_by_how_much():
    pacing = Pacing(wall0=100.0, sim0=5.0, rate=1.0)
    assert pacing.behind(bridge=5.3, wall=100.5) == pytest.approx(0.2)
    assert pacing.behind(bridge=5.6, wall=100.5) == 0.0  # ahead (a step simulated early)
    assert Pacing(100.0, 5.0, 2.0).behind(5.6, 100.5) == pytest.approx(0.2)  # wall seconds
    assert Pacing(100.0, 5.0, 0.0).behind(5.0, 200.0) == 0.0  # unpaced: never late
