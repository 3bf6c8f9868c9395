"""The last gate before the bus: joint limits and a per-cycle speed cap on every goal.

:class:`GoalLimiter` turns wanted joint angles into goal ticks. Each cycle, each joint's
goal moves at most ``max_speed * dt`` from the previous goal and stays inside the joint's
effective limits (servo map, servo, MJCF); the goal ticks are then checked once more against
the servo's tick bounds, and a goal outside them is never sent (it raises instead).
Because clamping into an interval never moves a point away from a point inside it, the
speed cap still holds after the limit clamp. A goal counts as clamped when the limits moved
it by more than one tick: the radian limits are rounded inwards to whole ticks, so a target
exactly on a joint's range (as a plan checked against the robot model may hold) is moved by
a fraction of a tick, which is the servo's resolution, not a clamp.
"""

from __future__ import annotations

import numpy as np

from humotion.errors import HardwareError
from humotion.hardware.servo_map import ServoMap


class GoalLimiter:
    """Limits and speed cap for the servos of ``servo_map``, in map order.

    Args:
        servo_map: servos with their limits and ``max_speed`` (rad/s).
        dt: control period, seconds.
        max_speed: optional global cap, rad/s, applied on top of the per-joint ones.

    Attributes:
        lower, upper: (J,) effective radian limits.
        tolerance: (J,) one tick in radians: a smaller change by the limits is not a clamp.
        clamped: how many goal values the limits moved by more than ``tolerance`` so far.
        speed_capped: how many goal values the speed cap changed so far.
        out_of_limits: goal ticks found outside the servo bounds (refused, never sent).
    """

    def __init__(self, servo_map: ServoMap, dt: float, *, max_speed: float | None = None):
        self.servos = servo_map.servos
        limits = np.array([s.limits for s in self.servos], dtype=np.float64)
        self.lower, self.upper = limits[:, 0], limits[:, 1]
        speeds = np.array([s.max_speed for s in self.servos], dtype=np.float64)
        if max_speed is not None:
            speeds = np.minimum(speeds, max_speed)
        self.max_speed = speeds
        self.dt = dt
        self.bounds = np.array([s.bounds for s in self.servos], dtype=np.int64)
        self.tolerance = np.array([s.model.rad_per_tick for s in self.servos], dtype=np.float64)
        self.previous: np.ndarray | None = None
        self.clamped = 0
        self.speed_capped = 0
        self.out_of_limits = 0

    def reset(self, present: np.ndarray) -> None:
        """Start from the ``present`` (J,) radians, clamped into the limits."""
        self.previous = np.clip(np.asarray(present, dtype=np.float64), self.lower, self.upper)

    def step(self, wanted: np.ndarray, speed: np.ndarray | float | None = None) -> np.ndarray:
        """(J,) goal radians for ``wanted`` (J,) radians: speed-capped (``speed`` rad/s,
        default the per-joint max), then clamped into the limits."""
        wanted = np.asarray(wanted, dtype=np.float64)
        if not np.isfinite(wanted).all():
            raise HardwareError("refusing a non-finite goal angle")
        cap = self.max_speed if speed is None else np.minimum(self.max_speed, speed)
        goal = wanted
        if self.previous is not None:
            step = cap * self.dt
            goal = np.clip(wanted, self.previous - step, self.previous + step)
            self.speed_capped += int(np.count_nonzero(goal != wanted))
        limited = np.clip(goal, self.lower, self.upper)
        self.clamped += int(np.count_nonzero(self.excess(goal) > self.tolerance))
        self.previous = limited
        return limited

    def excess(self, angles: np.ndarray) -> np.ndarray:
        """How far (radians, >= 0) each of ``angles`` (..., J) lies outside the limits."""
        return np.maximum(np.maximum(self.lower - angles, angles - self.upper), 0.0)

    def to_ticks(self, goal: np.ndarray) -> dict[int, int]:
        """{id: ticks} for (J,) goal radians; raises if any tick leaves the servo's bounds."""
        out = {}
        for s, q, (lo, hi) in zip(self.servos, goal, self.bounds):
            t = s.to_ticks(float(q))
            if not lo <= t <= hi:  # unreachable by construction; never send it anyway
                self.out_of_limits += 1
                raise HardwareError(f"goal {t} for servo {s.id} ({s.joint}) is outside [{lo}, {hi}]")
            out[s.id] = t
        return out
