from collections import Counter

import numpy as np

from humotion.motion.datasets import index_clips, load_clip


def test_index_covers_all_sets_with_labels_and_split(shared_data):
    clips = index_clips(shared_data)
    by_set = Counter(c.dataset for c in clips)
    assert by_set["bandai1"] == 174 and by_set["bandai2"] == 465
    assert by_set["cmu"] >= 95
    splits = {c.split for c in clips}
    assert splits == {"train", "test"}
    cmu_actions = {c.action for c in clips if c.dataset == "cmu"}
    for action in cmu_actions:  # every CMU action has both splits, absent files notwithstanding
        assert {c.split for c in clips if c.action == action} == {"train", "test"}, action
    # no file is in both splits unless split by time
    for c in clips:
        if c.frames == (0.0, 1.0):
            assert sum(d.path == c.path for d in clips) == 1


def test_time_split_clip_loads_its_part(shared_data):
    clips = [c for c in index_clips(shared_data, datasets=("cmu",)) if c.action == "washwindow"]
    parts = sorted((c for c in clips if c.frames != (0.0, 1.0)), key=lambda c: c.frames)
    a, b = load_clip(parts[0]), load_clip(parts[1])
    full = load_clip(type(parts[0])(parts[0].path, "cmu", "washwindow", "", "test"))
    assert a.num_frames + b.num_frames == full.num_frames
    np.testing.assert_array_equal(b.positions[0], full.positions[a.num_frames])
