"""Pacing between keys: the keys stay, the path stays, the rush is spread out."""

import numpy as np

from humotion.motion.canonical import CANONICAL
from humotion.motion.motion import Motion
from humotion.motion.pacing import eased_source, pace_between_keys


def _rushed():
    # One joint moves 1 m in the first 3 frames of a 20-frame interval, then waits.
    p = np.zeros((21, 21, 3), np.float32)
    p[:, 5, 0] = np.minimum(np.arange(21) / 3.0, 1.0)
    return Motion(p, 25.0, CANONICAL)


def test_keys_stay_and_the_rush_is_spread():
    m = _rushed()
    out = pace_between_keys(m, np.array([0, 20]))
    np.testing.assert_array_equal(out.positions[[0, 20]], m.positions[[0, 20]])
    step_in = np.abs(np.diff(m.positions[:, 5, 0])).max()
    step_out = np.abs(np.diff(out.positions[:, 5, 0])).max()
    assert step_out < 0.3 * step_in  # 1/3 m per frame before; smoothstep peak 1.5/20 after
    assert np.all(np.diff(out.positions[:, 5, 0]) >= -1e-6)  # same path, never back


def test_eased_source_is_monotone_and_pins_the_keys():
    arc = np.concatenate([[0.0], np.cumsum(np.r_[np.ones(5), np.zeros(10), np.ones(5)])])
    src = eased_source(arc, np.array([0, 10, 20]))
    assert src[0] == 0 and src[10] == 10 and src[20] == 20
    assert np.all(np.diff(src) >= -1e-9)


def test_a_hold_between_equal_keys_is_left_alone():
    p = np.zeros((10, 21, 3), np.float32)
    m = Motion(p, 25.0, CANONICAL)
    np.testing.assert_array_equal(pace_between_keys(m, np.array([0, 9])).positions, p)
