"""RecentValues, the control thread's summaries of its recent ticks: the same numbers as a
deque(maxlen) through np.percentile, whatever was appended and however often it wrapped."""
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sfp_ros.control.recent import RecentValues

finite = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 40), st.lists(finite, max_size=120),
       st.lists(st.floats(0.0, 100.0), min_size=1, max_size=4))
def test_summaries_are_np_percentile_of_the_last_values(capacity, values, percentiles):
    recent, reference = RecentValues(capacity), deque(maxlen=capacity)
    for value in values:
        recent.append(value)
        reference.append(value)
    assert len(recent) == len(reference)
    assert list(recent) == list(reference)  # oldest first, as the deque
    summary = recent.summary(tuple(percentiles), empty=-1.0)
    if not reference:
        assert summary == (-1.0,) * (len(percentiles) + 1)
        return
    expected = [*np.percentile(np.array(reference), percentiles), max(reference)]
    assert summary == pytest.approx(expected, rel=1e-12, abs=1e-9)


def test_a_capacity_below_one_is_refused():
    with pytest.raises(ValueError, match="capacity"):
        RecentValues(0)
