"""Human foot contacts and treadmill travel, from the data."""

import numpy as np

from humotion.retarget.contacts import detect_foot_contacts, floor_levels, reconstruct_root_travel


def _walk(T=120, fps=30.0, speed=1.2):
    """Feet alternating: a planted foot is still on the floor, a swinging one moves 2x speed, lifted."""
    t = np.arange(T)
    phase = (t // 15) % 2  # 0.5 s steps
    feet = np.zeros((T, 2, 3))
    x = np.zeros(2)
    for k in range(T):
        swing = 1 - phase[k]  # which foot swings
        x[swing] += 2 * speed / fps
        feet[k, :, 0] = x
        feet[k, swing, 2] = 0.05 * np.sin(np.pi * (k % 15) / 15) + 0.0
    feet[:, :, 2] += 0.08  # ankle joint height above the floor
    return feet, phase


def test_planted_foot_is_in_contact_swinging_foot_is_not():
    feet, phase = _walk()
    levels = floor_levels([feet[:, 0], feet[:, 1]], [])
    left = detect_foot_contacts(feet[:, 0], None, 30.0, floor=levels)
    right = detect_foot_contacts(feet[:, 1], None, 30.0, floor=levels)
    # The right foot (index 1) swings while phase == 0; check the middle of each step.
    mid = (np.arange(len(phase)) % 15 >= 4) & (np.arange(len(phase)) % 15 <= 10)
    assert left[mid & (phase == 0)].all() and not left[mid & (phase == 1)].any()
    assert right[mid & (phase == 1)].all() and not right[mid & (phase == 0)].any()


def test_foot_held_up_all_clip_is_never_in_contact():
    T = 60
    standing = np.tile([0.0, 0.1, 0.08], (T, 1))
    lifted = np.tile([0.0, -0.1, 0.25], (T, 1))
    levels = floor_levels([standing, lifted], [])
    assert detect_foot_contacts(standing, None, 30.0, floor=levels).all()
    assert not detect_foot_contacts(lifted, None, 30.0, floor=levels).any()


def test_treadmill_clip_gets_its_travel_back():
    feet, _ = _walk(speed=1.2)
    T = len(feet)
    # Treadmill: the root stays put and the planted foot slides backwards.
    root = np.zeros((T, 1, 3))
    root[:, 0, 2] = 0.9
    centre = feet[:, :, 0].mean(axis=1)
    tread = np.concatenate([root, feet], axis=1)
    tread[:, 1:, 0] -= centre[:, None]
    back = reconstruct_root_travel(tread, [1, 2], 30.0)
    travel = back[-1, 0, 0] - back[0, 0, 0]
    assert travel > 0.8 * 1.2 * T / 30.0 * 0.9  # most of the walked distance comes back
    # A clip that already travels is left alone.
    walking = np.concatenate([root + np.array([1.0, 0, 0]) * centre[:, None, None], feet], axis=1)
    assert np.array_equal(reconstruct_root_travel(walking, [1, 2], 30.0), walking)
