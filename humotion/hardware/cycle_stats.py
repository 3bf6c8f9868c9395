"""Running statistics of a stream's cycles, in memory that does not grow with its length.

:class:`CycleStats` takes each cycle as it ends (start, deadline, bus time, goal, present)
and keeps only counters, per-joint maxima and fixed histograms, so a stream of an hour costs
what a stream of a second does (a few hundred kB, allocated before the first cycle). The
full per-cycle record is :class:`humotion.hardware.stream.CycleLog`, kept only when a log
file is asked for.

Percentiles come from :class:`Histogram`: 1 us bins up to 20 ms, 0.1 ms bins up to 2 s, an
overflow bin above; a percentile is the upper edge of its bin, so it is never reported
smaller than measured (at most 1 us larger below 20 ms).
"""

from __future__ import annotations

import math

import numpy as np

FINE_MS, FINE_STEP_MS = 20.0, 0.001
COARSE_MS, COARSE_STEP_MS = 2000.0, 0.1
_FINE_BINS = int(round(FINE_MS / FINE_STEP_MS))
_COARSE_BINS = int(round((COARSE_MS - FINE_MS) / COARSE_STEP_MS))


class Histogram:
    """Counts of non-negative values in milliseconds (negative ones count as 0)."""

    def __init__(self):
        self.counts = np.zeros(_FINE_BINS + _COARSE_BINS + 1, dtype=np.int64)
        self.n = 0
        self.max = 0.0

    @staticmethod
    def _bin(ms: float) -> int:
        if ms < FINE_MS:
            return max(0, int(ms / FINE_STEP_MS))
        return min(_FINE_BINS + int((ms - FINE_MS) / COARSE_STEP_MS), _FINE_BINS + _COARSE_BINS)

    @staticmethod
    def _upper_edge(index: int) -> float:
        if index < _FINE_BINS:
            return (index + 1) * FINE_STEP_MS
        return FINE_MS + (index - _FINE_BINS + 1) * COARSE_STEP_MS

    def add(self, ms: float) -> None:
        self.counts[self._bin(ms)] += 1
        self.n += 1
        if ms > self.max:
            self.max = ms

    def percentile(self, q: float) -> float:
        """The ``q``-th percentile (0..100), ms: the upper edge of its bin, capped by the max."""
        if self.n == 0:
            return 0.0
        rank = max(1, math.ceil(q / 100.0 * self.n))
        index = int(np.searchsorted(np.cumsum(self.counts), rank))
        return min(self._upper_edge(index), self.max)


class CycleStats:
    """Rate, jitter, lateness, bus time and tracking error over every cycle so far.

    Args:
        joints: joint names (J), in goal / present order.
        period: nominal control period, s.
        tracked_phase: the phase whose cycles count for the tracking error (the motion).
    """

    def __init__(self, joints, period: float, tracked_phase: int):
        self.joints = tuple(joints)
        self.period = period
        self.tracked_phase = tracked_phase
        self.cycles = 0
        self.phase_counts: dict[int, int] = {}
        self.first_start = self.last_start = math.nan
        self.last_lateness_ms = 0.0
        self.period_max_ms = 0.0
        self.jitter = Histogram()
        self.lateness = Histogram()
        self.bus = Histogram()
        self.bus_sum_ms = 0.0
        self.max_error = np.zeros(len(self.joints))
        self.sq_error_sum = 0.0
        self.error_count = 0

    def add(self, start: float, deadline: float, phase: int, goal, present, bus_s: float) -> None:
        """One cycle: start and deadline (s), phase, goal and present (J,) radians, bus time (s)."""
        if self.cycles:
            period_ms = (start - self.last_start) * 1e3
            self.jitter.add(abs(period_ms - self.period * 1e3))
            if period_ms > self.period_max_ms:
                self.period_max_ms = period_ms
        else:
            self.first_start = start
        self.cycles += 1
        self.last_start = start
        self.last_lateness_ms = (start - deadline) * 1e3
        self.lateness.add(self.last_lateness_ms)
        self.phase_counts[phase] = self.phase_counts.get(phase, 0) + 1
        self.bus.add(bus_s * 1e3)
        self.bus_sum_ms += bus_s * 1e3
        if phase == self.tracked_phase:
            err = np.abs(np.subtract(present, goal))
            np.maximum(self.max_error, err, out=self.max_error)
            self.sq_error_sum += float(np.dot(err, err))
            self.error_count += err.size

    def summary(self) -> dict:
        """The report's timing and tracking fields (ms, Hz, radians); zeros before a cycle."""
        out = {"achieved_rate_hz": 0.0, "period_jitter_p99_ms": 0.0, "period_jitter_max_ms": 0.0, "period_max_ms": 0.0,
               "lateness_p99_ms": 0.0, "drift_ms": 0.0, "duration_s": 0.0, "bus_time_mean_ms": 0.0,
               "bus_time_p99_ms": 0.0, "max_tracking_error_rad": 0.0, "rms_tracking_error_rad": 0.0,
               "max_tracking_error_joint": ""}
        if not self.cycles:
            return out
        span = self.last_start - self.first_start
        out.update(
            achieved_rate_hz=(self.cycles - 1) / span if span > 0 else 0.0,
            period_jitter_p99_ms=self.jitter.percentile(99), period_jitter_max_ms=self.jitter.max,
            period_max_ms=self.period_max_ms,
            lateness_p99_ms=self.lateness.percentile(99), drift_ms=self.last_lateness_ms, duration_s=span,
            bus_time_mean_ms=self.bus_sum_ms / self.cycles, bus_time_p99_ms=self.bus.percentile(99),
        )
        if self.error_count:
            out.update(max_tracking_error_rad=float(self.max_error.max()),
                       rms_tracking_error_rad=math.sqrt(self.sq_error_sum / self.error_count),
                       max_tracking_error_joint=self.joints[int(np.argmax(self.max_error))])
        return out
