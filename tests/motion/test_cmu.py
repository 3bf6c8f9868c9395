import numpy as np
import pytest

from humotion.errors import InputError
from humotion.motion.canonical import to_canonical
from humotion.motion.cmu import read_cmu


def test_walking_plausible(shared_data):
    m = read_cmu(shared_data / "cmu/train/walking/walking_1.txt")
    assert m.positions.shape == (344, 38, 3) and m.fps == 120.0 and m.action == "walking"
    c = to_canonical(m)
    head = c.joint("head")[:, 2]
    assert 1.2 < head.min() and head.max() < 1.9
    assert np.ptp(m.skeleton.bone_lengths(m.positions), axis=0).max() < 1e-3
    # feet near the floor: the lower ankle within 12 cm of z = 0 on most frames
    low = np.minimum(c.joint("l_ankle")[:, 2], c.joint("r_ankle")[:, 2])
    assert np.median(low) < 0.12
    # the figure faces +x: toes ahead of the ankles
    assert np.median(c.joint("l_toe")[:, 0] - c.joint("l_ankle")[:, 0]) > 0.05
    # left is +y
    assert np.median(c.joint("l_hip")[:, 1] - c.joint("r_hip")[:, 1]) > 0.1
    # stride ~1 s at 120 fps
    d = c.joint("l_ankle")[:, 0] - c.joint("r_ankle")[:, 0]
    d = d - d.mean()
    ac = np.correlate(d, d, "full")[len(d) - 1:]
    period = (np.argmax(ac[60:250]) + 60) / m.fps
    assert 0.8 < period < 1.4


def test_wrong_column_count(tmp_path):
    f = tmp_path / "bad.txt"
    f.write_text(",".join(["0"] * 117) + "\n" + ",".join(["0"] * 116) + "\n")
    with pytest.raises(InputError) as e:
        read_cmu(f)
    assert e.value.line == 2 and "117" in str(e.value)


def test_nan(tmp_path):
    f = tmp_path / "bad.txt"
    f.write_text(",".join(["0"] * 116 + ["nan"]) + "\n")
    with pytest.raises(InputError, match="NaN"):
        read_cmu(f)
