"""Reader for Human3.6M as distributed by VideoPose3D (``data_3d_h36m.npz``).

Layout: ``positions_3d`` holds a pickled dict ``{subject: {action: (T, 32, 3) array}}`` of
world-frame joint locations in metres at 50 fps. The H3.6M world frame is already z-up;
it is used as it is (the figure's heading is whatever the capture had). Joints are named
``j0`` .. ``j31`` (see :data:`humotion.motion.canonical.JOINT_MAPS`). H3.6M is
licence-restricted: nothing of it ships with humotion.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humotion.errors import InputError
from humotion.motion.motion import Motion
from humotion.motion.skeleton import Skeleton

H36M_FPS = 50.0
H36M_PARENTS = np.array([-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 12, 16, 17, 18, 19, 20, 19, 22, 12,
                         24, 25, 26, 27, 28, 27, 30])
H36M_SKELETON = Skeleton(tuple(f"j{i}" for i in range(32)), H36M_PARENTS)


def _load_table(path: Path) -> dict:
    try:
        with np.load(path, allow_pickle=True) as z:
            if "positions_3d" not in z:
                raise InputError("no 'positions_3d' array (expected VideoPose3D's data_3d_h36m.npz)", path=path)
            table = z["positions_3d"].item()
    except FileNotFoundError:
        raise InputError("no such file", path=path) from None
    except (ValueError, OSError) as e:
        raise InputError(f"not a VideoPose3D .npz ({e})", path=path) from None
    if not isinstance(table, dict):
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
    arr = np.asarray(table[subject][action], dtype=np.float32)
    if arr.ndim != 3 or arr.shape[1:] != (32, 3):
        raise InputError(f"{subject}/{action} has shape {arr.shape}, expected (T, 32, 3)", path=path, field=f"{subject}/{action}")
    label = action.split(" ")[0].lower()
    return Motion(arr, H36M_FPS, H36M_SKELETON, action=label, source=f"{path}:{subject}/{action}", meta={"format": "h36m"})
