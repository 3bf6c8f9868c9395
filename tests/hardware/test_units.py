"""Radians <-> ticks: round trips within a tick, clamping to joint and servo limits."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from humotion.hardware.control_table import XM430_W350
from humotion.hardware.servo_map import JointServo
from humotion.hardware.units import radians_to_ticks, tick_bounds, ticks_to_radians  # noqa: I001

RAD_PER_TICK = 2 * math.pi / 4096


def servo(direction=1, offset=0, lower=-2.0, upper=1.5, min_ticks=0, max_ticks=4095):
    return JointServo("j", 1, XM430_W350, direction, offset, lower, upper, min_ticks, max_ticks)


def test_zero_is_center_tick_and_one_turn_is_4096():
    s = servo(lower=-3.1, upper=3.1)
    assert radians_to_ticks(s, 0.0) == 2048
    assert radians_to_ticks(s, math.pi / 2) == 2048 + 1024
    assert ticks_to_radians(s, 1024) == pytest.approx(-math.pi / 2)
    assert radians_to_ticks(servo(direction=-1, lower=-3.1, upper=3.1), math.pi / 2) == 2048 - 1024
    assert radians_to_ticks(servo(offset=100, lower=-3.1, upper=3.1), 0.0) == 2148


@given(st.floats(-2.0, 1.5), st.sampled_from([1, -1]), st.integers(-300, 300))
def test_radians_round_trip_within_one_tick(q, direction, offset):
    s = servo(direction, offset)
    t = radians_to_ticks(s, q)
    err = abs(ticks_to_radians(s, t) - q)
    assert err <= RAD_PER_TICK  # within one tick everywhere (limits round inwards) ...
    lo, hi = s.limits
    if lo <= q <= hi:
        assert err <= 0.5 * RAD_PER_TICK + 1e-12  # ... and within half a tick inside them
    assert radians_to_ticks(s, ticks_to_radians(s, t)) == t


@given(st.integers(0, 4095), st.sampled_from([1, -1]), st.integers(-300, 300))
def test_ticks_round_trip_exactly_inside_the_bounds(t, direction, offset):
    s = servo(direction, offset)
    lo, hi = tick_bounds(s)
    if lo <= t <= hi:
        assert radians_to_ticks(s, ticks_to_radians(s, t)) == t


@given(st.floats(-50, 50), st.sampled_from([1, -1]), st.integers(-2048, 2048))
def test_never_outside_joint_or_servo_limits(q, direction, offset):
    s = servo(direction, offset, min_ticks=500, max_ticks=3500)
    lo, hi = tick_bounds(s)
    if lo > hi:
        return  # an offset that leaves no range is rejected by the servo map loader
    t = radians_to_ticks(s, q)
    assert 500 <= t <= 3500 and lo <= t <= hi
    assert -2.0 - 1e-9 <= ticks_to_radians(s, t) <= 1.5 + 1e-9


def test_clamps_to_the_tighter_of_radian_and_tick_limits():
    s = servo(lower=-3.0, upper=3.0, min_ticks=1000, max_ticks=3000)
    assert radians_to_ticks(s, -3.0) == 1000 and radians_to_ticks(s, 3.0) == 3000
    s = servo(lower=-0.5, upper=0.5)
    assert radians_to_ticks(s, 10.0) == math.floor(2048 + 0.5 / RAD_PER_TICK)
    assert radians_to_ticks(s, -10.0) == math.ceil(2048 - 0.5 / RAD_PER_TICK)


def test_nan_is_refused():
    with pytest.raises(ValueError, match="NaN"):
        radians_to_ticks(servo(), float("nan"))
