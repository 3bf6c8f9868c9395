"""GoalLimiter: whatever is wanted, goals stay inside the limits and within the speed cap."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from humotion.errors import HardwareError
from humotion.hardware.safety import GoalLimiter

DT = 1 / 125


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, (40, 20), elements=st.floats(-20, 20)), st.floats(0.05, 8.0))
def test_goals_stay_in_limits_and_under_the_speed_cap(servo_map, wanted, max_speed):
    limiter = GoalLimiter(servo_map, DT, max_speed=max_speed)
    limiter.reset(np.zeros(20))
    previous = limiter.previous.copy()
    caps = np.minimum([s.max_speed for s in servo_map.servos], max_speed) * DT
    for row in wanted:
        goal = limiter.step(row)
        assert (goal >= limiter.lower).all() and (goal <= limiter.upper).all()
        assert (np.abs(goal - previous) <= caps + 1e-12).all()
        ticks = limiter.to_ticks(goal)
        for s in servo_map.servos:
            lo, hi = s.bounds
            assert lo <= ticks[s.id] <= hi
        previous = goal
    assert limiter.out_of_limits == 0


def test_counts_what_it_changed(servo_map):
    limiter = GoalLimiter(servo_map, DT)
    middle = (limiter.lower + limiter.upper) / 2
    limiter.reset(middle)
    limiter.step(middle + 0.001)  # small: untouched
    assert limiter.clamped == 0 and limiter.speed_capped == 0
    limiter.step(np.full(20, 10.0))  # far: every joint capped
    assert limiter.speed_capped == 20


def test_refuses_nan(servo_map):
    limiter = GoalLimiter(servo_map, DT)
    with pytest.raises(HardwareError, match="non-finite"):
        limiter.step(np.full(20, np.nan))
