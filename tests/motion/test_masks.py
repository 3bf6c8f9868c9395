import numpy as np
import pytest

from humotion.errors import InputError
from humotion.motion import masks


def test_prediction():
    m = masks.prediction_mask(64, 21, 10)
    assert m.shape == (64, 21) and m[:10].all() and not m[10:].any()


def test_completion_centred_and_arbitrary():
    m = masks.completion_mask(64, 21, 30)
    assert not m[17:47].any() and m[:17].all() and m[47:].all()
    m = masks.completion_mask(64, 21, 5, start=0)
    assert not m[:5].any() and m[5:].all()
    with pytest.raises(InputError):
        masks.completion_mask(64, 21, 10, start=60)


def test_interpolation():
    m = masks.interpolation_mask(64, 21, [0, 20, 63])
    assert m[[0, 20, 63]].all() and m.sum() == 3 * 21


def test_recovery_is_joint_and_frame_subset():
    m = masks.recovery_mask(np.random.default_rng(1), 64, 21, 0.3, 0.5)
    frames_missing = (~m).any(axis=1)
    joints_missing = (~m).any(axis=0)
    # the missing region is a product of a frame set and a joint set
    assert np.array_equal(~m, np.outer(frames_missing, joints_missing))
    assert 0 < masks.missing_ratio(m) < 1


def test_random_mixture_covers_all_tasks():
    rng = np.random.default_rng(0)
    kinds = set()
    for _ in range(200):
        m = masks.random_task_mask(rng, 64, 21)
        assert m.shape == (64, 21) and m.dtype == bool
        rows_uniform = (m == m[:, :1]).all()
        if not rows_uniform:
            kinds.add("recovery")
        elif m[0].all() and not m[-1].any():
            kinds.add("prediction")
        elif m[0].all() and m[-1].all():
            kinds.add("completion-or-interpolation")
        else:
            kinds.add("other")
    assert {"recovery", "prediction", "completion-or-interpolation"} <= kinds
