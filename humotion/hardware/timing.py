"""Clocks for the control loop: absolute deadlines on ``time.monotonic``, so errors never add up.

Cycle ``k`` starts at ``t0 + k * period``; a late cycle does not push later ones back (no
drift). :class:`MonotonicClock` sleeps to a little before a deadline, then spins the rest,
which keeps the period jitter well under a millisecond on a normal Linux kernel.
:class:`SimulatedClock` jumps straight to each deadline (the dry run: instant, deterministic).
:func:`no_gc_pauses` keeps Python's cyclic garbage collector out of the loop;
:func:`use_realtime_priority` and :func:`lock_memory` keep the scheduler and page faults out;
:func:`pin_to_cpus` keeps a process on chosen CPUs.
"""

from __future__ import annotations

import contextlib
import gc
import os
import sys
import time

import numpy as np


def use_realtime_priority(priority: int = 40, pid: int = 0) -> bool:
    """Put ``pid`` (0: this thread) under SCHED_FIFO at ``priority``, as the OP3's own
    controller runs, so other load cannot delay the control loop. Needs root or
    CAP_SYS_NICE; returns False (and changes nothing) where it is not allowed."""
    try:
        os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(priority))
        return True
    except (AttributeError, PermissionError, OSError):
        return False


def lock_memory() -> bool:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)``: keep every page of this process in RAM, so a
    page the kernel reclaimed under memory pressure cannot stall a real-time loop on a
    fault. Needs root, CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK; returns False (and
    changes nothing) where it is not allowed or not available (not Linux)."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        return sys.platform.startswith("linux") and libc.mlockall(1 | 2) == 0  # MCL_CURRENT | MCL_FUTURE
    except (OSError, AttributeError):
        return False


def pin_to_cpus(cpus, pid: int = 0) -> bool:
    """Run ``pid`` (0: this process's calling thread) only on the CPUs ``cpus`` (ints).
    Returns False (and changes nothing) where it is not allowed or not available."""
    try:
        os.sched_setaffinity(pid, set(cpus))
        return True
    except (AttributeError, PermissionError, OSError, ValueError):
        return False


def restore_normal_priority(pid: int = 0) -> None:
    """Back to the default time-sharing scheduler."""
    try:
        os.sched_setscheduler(pid, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, PermissionError, OSError):
        pass


@contextlib.contextmanager
def no_gc_pauses():
    """Collect once, freeze every object alive, and keep the cyclic collector off inside.

    A full collection walks every tracked object: with torch imported (what the ``humotion``
    CLI loads) that is ~210,000 objects and 110-190 ms on a 2-core machine, longer than a
    status timeout, and it stops every thread of the process (the in-process virtual bus
    too). It runs when enough container objects have survived since the last one, so a
    stream that keeps a per-cycle record ends up triggering one minutes in. Reference
    counting still frees everything the loop allocates; only reference cycles would wait,
    and the loop makes none (the soak benchmark measures the memory). Restored on exit.
    """
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


class Clock:
    """Base: ``now()`` in seconds, ``sleep_until(t)``."""

    def now(self) -> float:
        raise NotImplementedError

    def sleep_until(self, deadline: float) -> None:
        raise NotImplementedError


class MonotonicClock(Clock):
    """``time.monotonic`` with a sleep-then-spin wait (``spin_s`` of busy wait at the end)."""

    def __init__(self, spin_s: float = 0.0012):
        self.spin_s = spin_s

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, deadline: float) -> None:
        remaining = deadline - time.monotonic()
        if remaining > self.spin_s:
            time.sleep(remaining - self.spin_s)
        while time.monotonic() < deadline:
            pass


class SimulatedClock(Clock):
    """A clock that only moves when waited on: ``sleep_until`` sets the time."""

    def __init__(self, start: float = 0.0):
        self.t = start

    def now(self) -> float:
        return self.t

    def sleep_until(self, deadline: float) -> None:
        self.t = max(self.t, deadline)


def period_stats(starts, deadlines, period: float) -> dict:
    """Statistics of cycle start times ``starts`` (N,) s against their ``deadlines`` (N,) s.

    Returns achieved_rate_hz (cycles per second over the run), period_jitter_p99_ms and
    period_jitter_max_ms (|actual period - nominal period|), lateness_p99_ms (start minus
    deadline) and drift_ms: the last cycle's lateness, i.e. how far the loop has slipped
    from the ideal schedule by the end (0 for a drift-free loop, whatever the run length).
    """
    starts = np.asarray(starts, dtype=np.float64)
    deadlines = np.asarray(deadlines, dtype=np.float64)
    out = {"achieved_rate_hz": 0.0, "period_jitter_p99_ms": 0.0, "period_jitter_max_ms": 0.0,
           "lateness_p99_ms": 0.0, "drift_ms": 0.0}
    if len(starts) == 0:
        return out
    late = (starts - deadlines) * 1e3
    out["lateness_p99_ms"] = float(np.percentile(late, 99))
    out["drift_ms"] = float(late[-1])
    if len(starts) >= 2:
        jitter = np.abs(np.diff(starts) - period) * 1e3
        out["achieved_rate_hz"] = float((len(starts) - 1) / (starts[-1] - starts[0]))
        out["period_jitter_p99_ms"] = float(np.percentile(jitter, 99))
        out["period_jitter_max_ms"] = float(jitter.max())
    return out
