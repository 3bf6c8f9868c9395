"""Helpers shared by the hardware tests (a uniquely named module: tests have no packages)."""

from __future__ import annotations

import threading
import time

import numpy as np

from humotion.motion.robot_motion import RobotMotion

# Status timeout on the virtual bus: 2 x latency + 2 ms. Generous, so a busy test machine
# never fakes a fault; injected faults are still caught in well under a second.
LATENCY_MS = 100.0


def make_motion(servo_map, seconds=1.0, fps=30.0, *, amplitude=0.3, freq=0.5, free_joint=False, seed=0):
    """A RobotMotion over the servo map's joints: each joint swings around the middle of its
    limits (amplitude x half range); ``amplitude`` > 1 drives it beyond the limits."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(seconds * fps)) + 1) / fps
    cols = []
    for s in servo_map.servos:
        lo, hi = s.limits
        mid, half = (lo + hi) / 2, (hi - lo) / 2
        phase = rng.uniform(0, 2 * np.pi)
        cols.append(mid + amplitude * half * np.sin(2 * np.pi * freq * t + phase))
    q = np.stack(cols, axis=1)
    if free_joint:
        root = np.zeros((len(t), 7))
        root[:, 2] = 0.28
        root[:, 3] = 1.0
        q = np.concatenate([root, q], axis=1)
    return RobotMotion(qpos=q, fps=fps, joint_names=servo_map.joints, robot="humo20", has_free_joint=free_joint)


def when_streaming(bus, action, *, goals=20, timeout=30.0) -> threading.Thread:
    """Call ``action()`` from a thread once ``bus`` has received ``goals`` goal writes (the
    stream is under way), or after ``timeout`` seconds. Returns the started thread."""

    def wait():
        end = time.monotonic() + timeout
        while time.monotonic() < end and len(bus.instructions("SYNC_WRITE")) < goals:
            time.sleep(0.01)
        action()

    thread = threading.Thread(target=wait, daemon=True)
    thread.start()
    return thread
