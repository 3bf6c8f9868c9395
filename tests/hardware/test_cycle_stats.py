"""CycleStats: the report's figures from fixed memory, agreeing with the full per-cycle arrays."""

import numpy as np

from humotion.hardware.cycle_stats import CycleStats, Histogram
from humotion.hardware.timing import period_stats


def test_a_histogram_percentile_is_never_below_the_exact_one_and_at_most_a_bin_above():
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.exponential(0.05, 5000), rng.uniform(20, 40, 30)])  # ms, a long tail
    h = Histogram()
    for v in values:
        h.add(float(v))
    for q in (50, 99, 99.9):
        exact = float(np.percentile(values, q, method="inverted_cdf"))
        step = 0.001 if exact < 20 else 0.1
        assert exact <= h.percentile(q) <= exact + step + 1e-12
    assert h.max == values.max() and h.percentile(100) == values.max()


def test_cycle_stats_match_the_full_record_and_do_not_grow():
    rng = np.random.default_rng(1)
    period, n, joints = 0.008, 3000, ("a", "b", "c")
    deadlines = 100.0 + np.arange(n) * period
    starts = deadlines + rng.exponential(0.0002, n)
    goal = rng.normal(size=(n, 3))
    present = goal + rng.normal(scale=0.01, size=(n, 3))
    phases = np.where(np.arange(n) < 100, 0, 2)
    stats = CycleStats(joints, period, tracked_phase=2)
    sizes = None
    for k in range(n):
        stats.add(starts[k], deadlines[k], int(phases[k]), goal[k], present[k], 0.003)
        if k == 10:
            sizes = [h.counts.nbytes for h in (stats.jitter, stats.lateness, stats.bus)]
    assert sizes == [h.counts.nbytes for h in (stats.jitter, stats.lateness, stats.bus)]
    got = stats.summary()
    want = period_stats(starts, deadlines, period)
    assert got["achieved_rate_hz"] == want["achieved_rate_hz"] and got["drift_ms"] == want["drift_ms"]
    exact_p99 = np.percentile(np.abs(np.diff(starts) - period) * 1e3, 99, method="inverted_cdf")
    assert exact_p99 <= got["period_jitter_p99_ms"] <= exact_p99 + 0.0011
    assert np.isclose(got["period_jitter_max_ms"], want["period_jitter_max_ms"], rtol=1e-9)
    assert np.isclose(got["period_max_ms"], np.diff(starts).max() * 1e3, rtol=1e-12)
    err = np.abs(present - goal)[100:]
    assert got["max_tracking_error_rad"] == err.max() and got["max_tracking_error_joint"] == joints[err.max(0).argmax()]
    assert np.isclose(got["rms_tracking_error_rad"], np.sqrt(np.mean(err ** 2)))
    assert stats.phase_counts == {0: 100, 2: n - 100} and np.isclose(got["bus_time_mean_ms"], 3.0)
