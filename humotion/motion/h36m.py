"""Reader for Human3.6M as distributed by VideoPose3D (``data_3d_h36m.npz``).

Layout: ``positions_3d`` holds a pickled dict ``{subject: {action: (T, 32, 3) array}}`` of
world-frame joint locations in metres at 50 fps. The H3.6M world frame is already z-up;
it is used as it is (the figure's heading is whatever the capture had). Joints are named
``j0`` .. ``j31`` (see :data:`humotion.motion.canonical.JOINT_MAPS`). H3.6M is
licence-restricted: nothing of it ships with humotion.

The pickle is read by :class:`_DataUnpickler`, which builds numpy arrays, dicts, lists and
strings and nothing else: a file whose pickle names any other function (``os.system``, ...)
is refused before anything runs.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

try:  # numpy >= 2
    from numpy._core import multiarray as _multiarray
    from numpy._core import numeric as _numeric
except ImportError:  # numpy 1.x
    from numpy.core import multiarray as _multiarray
    from numpy.core import numeric as _numeric

from humotion.errors import InputError
from humotion.fileio import load_npz
from humotion.motion.motion import Motion
from humotion.motion.skeleton import Skeleton

H36M_FPS = 50.0
H36M_PARENTS = np.array([-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 12, 16, 17, 18, 19, 20, 19, 22, 12,
                         24, 25, 26, 27, 28, 27, 30])
H36M_SKELETON = Skeleton(tuple(f"j{i}" for i in range(32)), H36M_PARENTS)


# What a pickled numpy array needs to be rebuilt (the names older numpy wrote included);
# dicts, lists, tuples, strings and numbers are pickle opcodes and need no function.
_ALLOWED = {
    ("numpy", "ndarray"): np.ndarray,
    ("numpy", "dtype"): np.dtype,
    ("numpy._core.multiarray", "_reconstruct"): _multiarray._reconstruct,
    ("numpy.core.multiarray", "_reconstruct"): _multiarray._reconstruct,
    ("numpy._core.numeric", "_frombuffer"): _numeric._frombuffer,
    ("numpy.core.numeric", "_frombuffer"): _numeric._frombuffer,
    ("_codecs", "encode"): __import__("_codecs").encode,  # protocol 2 writes bytes through it
}


class _DataUnpickler(pickle.Unpickler):
    """An unpickler that admits numpy arrays, dicts, lists and strings only."""

    def find_class(self, module: str, name: str):
        try:
            return _ALLOWED[(module, name)]
        except KeyError:
            raise pickle.UnpicklingError(f"refused to load {module}.{name}: this file may only hold "
                                         "numpy arrays, dicts, lists and strings") from None


def _unpickle(f) -> np.ndarray:
    return _DataUnpickler(f).load()


def _load_table(path: Path) -> dict:
    try:
        arrays = load_npz(path, unpickle=_unpickle)
        if "positions_3d" not in arrays:
            raise InputError("no 'positions_3d' array (expected VideoPose3D's data_3d_h36m.npz)", path=path)
        table = arrays["positions_3d"]
        table = table.item() if isinstance(table, np.ndarray) and table.shape == () else table
    except pickle.UnpicklingError as e:
        raise InputError(str(e), path=path) from None
    except (EOFError, ValueError, TypeError, AttributeError, IndexError, KeyError) as e:
        raise InputError(f"not a VideoPose3D .npz ({type(e).__name__}: {e})", path=path) from None
    if not isinstance(table, dict) or not all(isinstance(v, dict) for v in table.values()):
        raise InputError("positions_3d is not a {subject: {action: array}} dict", path=path)
    return table


def list_h36m(path) -> list[tuple[str, str]]:
    """(subject, action) pairs in the file."""
    table = _load_table(Path(path))
    return [(s, a) for s in sorted(table) for a in sorted(table[s])]


def read_h36m(path, subject: str, action: str) -> Motion:
    """One sequence: positions (T, 32, 3) float32 metres, z-up, 50 fps."""
    path = Path(path)
    table = _load_table(path)
    if subject not in table:
        raise InputError(f"no subject {subject!r}; has {', '.join(sorted(table))}", path=path, field="subject")
    if action not in table[subject]:
        raise InputError(f"no action {action!r} for {subject}", path=path, field="action")
    try:
        arr = np.asarray(table[subject][action], dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise InputError(f"{subject}/{action} is not an array ({e})", path=path, field=f"{subject}/{action}") from None
    if arr.ndim != 3 or arr.shape[1:] != (32, 3):
        raise InputError(f"{subject}/{action} has shape {arr.shape}, expected (T, 32, 3)", path=path, field=f"{subject}/{action}")
    label = action.split(" ")[0].lower()
    return Motion(arr, H36M_FPS, H36M_SKELETON, action=label, source=f"{path}:{subject}/{action}", meta={"format": "h36m"})
