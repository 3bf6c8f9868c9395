"""Period statistics and clocks of the control loop."""

import numpy as np
import pytest

from humotion.hardware.timing import MonotonicClock, SimulatedClock, period_stats


def test_period_stats_of_a_perfect_schedule():
    d = np.arange(100) * 0.008
    s = period_stats(d, d, 0.008)
    assert s["achieved_rate_hz"] == pytest.approx(125.0)
    assert s["period_jitter_p99_ms"] == pytest.approx(0.0, abs=1e-9) and s["drift_ms"] == pytest.approx(0.0, abs=1e-9)


def test_jitter_and_drift_are_told_apart():
    d = np.arange(1000) * 0.008
    jittery = d + np.where(np.arange(1000) % 2, 0.0005, 0.0)  # +-0.5 ms, no drift
    s = period_stats(jittery, d, 0.008)
    assert s["period_jitter_p99_ms"] == pytest.approx(0.5) and s["drift_ms"] == pytest.approx(0.5)
    drifting = np.arange(1000) * 0.0081  # 0.1 ms longer each period: drifts 99.9 ms
    s = period_stats(drifting, d, 0.008)
    assert s["period_jitter_p99_ms"] == pytest.approx(0.1) and s["drift_ms"] == pytest.approx(99.9)


def test_simulated_clock_jumps_to_deadlines():
    c = SimulatedClock()
    c.sleep_until(1.5)
    c.sleep_until(1.0)  # never goes back
    assert c.now() == 1.5


def test_monotonic_clock_never_wakes_early():
    c = MonotonicClock()
    for _ in range(5):
        deadline = c.now() + 0.002
        c.sleep_until(deadline)
        assert c.now() >= deadline


def test_realtime_priority_is_granted_or_refused_cleanly():
    import os

    from humotion.hardware.timing import restore_normal_priority, use_realtime_priority

    granted = use_realtime_priority(priority=1)
    try:
        assert (os.sched_getscheduler(0) == os.SCHED_FIFO) == granted
    finally:
        restore_normal_priority()
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
