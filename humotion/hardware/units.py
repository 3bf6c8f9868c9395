"""Joint radians <-> servo position ticks, with clamping to every limit.

A servo's tick for a joint angle ``q`` (radians) is::

    ticks = center_tick + zero_offset_ticks + direction * q / rad_per_tick

(XM430: 4096 ticks per turn, 2048 = 0 rad). :func:`radians_to_ticks` clamps the result into
the servo's *tick bounds*: the integer ticks that satisfy both the joint's radian limits and
the servo's Min/Max Position Limit, rounded inwards, so a commanded tick is never outside
either. ``ticks_to_radians(radians_to_ticks(q)) `` is within half a tick of ``q`` (inside the
limits), and ``radians_to_ticks(ticks_to_radians(t)) == t`` for every tick inside the bounds.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from humotion.hardware.servo_map import JointServo


def _raw_ticks(servo: "JointServo", radians: float) -> float:
    m = servo.model
    return m.center_tick + servo.zero_offset_ticks + servo.direction * radians / m.rad_per_tick


def ticks_to_radians(servo: "JointServo", ticks: int) -> float:
    """Joint angle (radians) of a position in ``ticks``; no clamping (it is a reading)."""
    m = servo.model
    return servo.direction * (int(ticks) - m.center_tick - servo.zero_offset_ticks) * m.rad_per_tick


def tick_bounds(servo: "JointServo") -> tuple[int, int]:
    """(lo, hi) integer ticks inside both the radian limits and the servo's tick limits."""
    a = _raw_ticks(servo, servo.lower)
    b = _raw_ticks(servo, servo.upper)
    lo_f, hi_f = min(a, b), max(a, b)
    # Round inwards, with a tiny tolerance so an exact tick boundary stays representable.
    lo = max(servo.min_ticks, math.ceil(lo_f - 1e-9))
    hi = min(servo.max_ticks, math.floor(hi_f + 1e-9))
    return lo, hi


def radians_to_ticks(servo: "JointServo", radians: float) -> int:
    """Goal ticks for ``radians``, rounded to the nearest tick and clamped into
    :func:`tick_bounds`. NaN raises ValueError (never a silent goal)."""
    if radians != radians:
        raise ValueError(f"NaN angle for joint {servo.joint}")
    lo, hi = servo.bounds
    t = round(_raw_ticks(servo, float(radians)))
    return lo if t < lo else hi if t > hi else t


def radian_bounds(servo: "JointServo") -> tuple[float, float]:
    """(lower, upper) radians that map inside the tick bounds: the effective joint limits."""
    lo, hi = servo.bounds
    a, b = ticks_to_radians(servo, lo), ticks_to_radians(servo, hi)
    return (min(a, b), max(a, b))


def clamp_radians(servo: "JointServo", radians: float) -> float:
    lo, hi = servo.limits
    return lo if radians < lo else hi if radians > hi else float(radians)
