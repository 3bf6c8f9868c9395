import numpy as np
import pytest

from humotion.errors import InputError
from humotion.motion.canonical import to_canonical
from humotion.motion.h36m import list_h36m, read_h36m


def _write(path, arr):
    np.savez(path, positions_3d=np.array({"S1": {"Walking 1": arr}, "S5": {"Directions": arr[:10]}}, dtype=object))


def test_reads_videopose3d_layout(tmp_path):
    rng = np.random.default_rng(0)
    arr = rng.normal(size=(40, 32, 3)).astype(np.float32)
    _write(tmp_path / "data_3d_h36m.npz", arr)
    assert list_h36m(tmp_path / "data_3d_h36m.npz") == [("S1", "Walking 1"), ("S5", "Directions")]
    m = read_h36m(tmp_path / "data_3d_h36m.npz", "S1", "Walking 1")
    assert m.fps == 50.0 and m.action == "walking"
    np.testing.assert_array_equal(m.positions, arr)
    c = to_canonical(m)
    np.testing.assert_array_equal(c.joint("r_knee"), arr[:, 2])
    np.testing.assert_array_equal(c.joint("l_wrist"), arr[:, 19])


def test_errors(tmp_path):
    _write(tmp_path / "d.npz", np.zeros((5, 32, 3)))
    with pytest.raises(InputError, match="subject"):
        read_h36m(tmp_path / "d.npz", "S9", "Walking 1")
    np.savez(tmp_path / "bad.npz", positions_3d=np.array({"S1": {"A": np.zeros((5, 17, 3))}}, dtype=object))
    with pytest.raises(InputError, match="32"):
        read_h36m(tmp_path / "bad.npz", "S1", "A")
