"""Reader for the CMU-Mocap benchmark's exp-map text format (Li et al., CVPR 2018 split).

Each line is one frame of 117 comma-separated floats: columns 0..2 the root position (the
reference forward kinematics reads them reversed: x = col 2, y = col 1, z = col 0), then 38
joints x 3 exponential-map values. The skeleton (parents, raw offsets x 70 = millimetres) is
``skeleton.json`` beside the ``train``/``test`` folders; a copy of its numbers is built in, so
a single file reads without it.

Forward kinematics follows the reference code (row vectors): ``R_i = expmap(r_i) @ R_parent``,
``p_i = (offset_i + t_i) @ R_parent + p_parent``. The result (y-up, +Z forward, +X left) is
converted to humotion's frame by the cyclic permutation (x, y, z) = (Z, X, Y), millimetres to
metres.

Frame rate: 120 fps. Measured on train/walking/walking_1.txt, a stride repeats every ~129
lines and lasts about a second, so the files hold CMU's capture rate, not 25 fps (the tests
check this). Floor: the files carry no floor, so z is shifted so that the 2nd percentile of
the lowest joint over the clip lies at z = 0 (documented choice; the lowest joints are the
toe ends, which rest on the floor).

Joints are named ``j0`` .. ``j37`` (see :data:`humotion.motion.canonical.JOINT_MAPS`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from humotion import limits
from humotion.errors import InputError
from humotion.fileio import read_text
from humotion.motion.motion import Motion
from humotion.motion.rotations import Y_UP_TO_Z_UP, expmap_to_matrix
from humotion.motion.skeleton import Skeleton

CMU_FPS = 120.0
N_COLUMNS = 117
OFFSET_SCALE_MM = 70.0
_PARENTS = [-1, 0, 1, 2, 3, 4, 5, 0, 7, 8, 9, 10, 11, 0, 13, 14, 15, 16, 17, 18, 15, 20, 21, 22, 23, 24, 25, 23, 27,
            15, 29, 30, 31, 32, 33, 34, 32, 36]
_OFFSETS_RAW = [
    [0, 0, 0], [0, 0, 0], [1.65674, -1.80282, 0.62477], [2.5972, -7.13576, 0], [2.49236, -6.8477, 0],
    [0.19704, -0.54136, 2.14581], [0, 0, 1.11249], [0, 0, 0], [-1.6107, -1.80282, 0.62476],
    [-2.59502, -7.12977, 0], [-2.4678, -6.78024, 0], [-0.23024, -0.63258, 2.13368], [0, 0, 1.11569],
    [0, 0, 0], [0.01961, 2.0545, -0.14112], [0.01021, 2.06436, -0.05921], [0, 0, 0],
    [0.00713, 1.56711, 0.14968], [0.03429, 1.56041, -0.10006], [0.01305, 1.6256, -0.05265], [0, 0, 0],
    [3.54205, 0.90436, -0.17364], [4.86513, 0, 0], [3.35554, 0, 0], [0, 0, 0], [0.66117, 0, 0],
    [0.53306, 0, 0], [0, 0, 0], [0.5412, 0, 0.5412], [0, 0, 0], [-3.49802, 0.75994, -0.32616],
    [-5.02649, 0, 0], [-3.36431, 0, 0], [0, 0, 0], [-0.73041, 0, 0], [-0.58887, 0, 0], [0, 0, 0],
    [-0.59786, 0, 0.59786],
]


def load_cmu_skeleton(path=None) -> tuple[np.ndarray, np.ndarray]:
    """(parents (38,), offsets (38, 3) millimetres) from a skeleton.json, or the built-in copy."""
    if path is None:
        return np.array(_PARENTS), np.array(_OFFSETS_RAW) * OFFSET_SCALE_MM
    path = Path(path)
    try:
        d = json.loads(path.read_text())
        return np.array(d["parents"]), np.array(d["offsets_raw"], float) * float(d["offset_scale"])
    except (OSError, ValueError, KeyError) as e:
        raise InputError(f"not a CMU skeleton.json ({e})", path=path) from None


def read_cmu(path, *, action: str | None = None, skeleton_json=None) -> Motion:
    """Read one CMU benchmark text file.

    Args:
        path: a ``<action>_<n>.txt`` file.
        action: label to attach; default: the name of the folder the file is in.
        skeleton_json: optional skeleton.json to use instead of the built-in numbers.
    Returns:
        Motion with positions (T, 38, 3) float32, metres, z-up, +x forward, 120 fps.
    """
    path = Path(path)
    lines = read_text(path, max_bytes=limits.MAX_MOTION_FILE_BYTES).splitlines()
    limits.check_frames(len(lines), path=path, field="frames")
    rows = []
    for k, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        tokens = line.split(",")
        if len(tokens) != N_COLUMNS:
            raise InputError(f"expected {N_COLUMNS} comma-separated values, got {len(tokens)}", path=path, line=k)
        try:
            values = [float(t) for t in tokens]
        except ValueError:
            raise InputError("non-number in frame", path=path, line=k) from None
        if not np.isfinite(values).all():
            raise InputError("NaN or infinity in frame", path=path, line=k)
        rows.append(values)
    if not rows:
        raise InputError("file has no frames", path=path)
    data = np.array(rows)
    parents, offsets = load_cmu_skeleton(skeleton_json)
    positions = cmu_forward_kinematics(data, parents, offsets) / 1000.0
    positions = positions @ Y_UP_TO_Z_UP.T
    floor = np.percentile(positions[:, :, 2].min(axis=1), 2)
    positions[:, :, 2] -= floor
    skeleton = Skeleton(tuple(f"j{i}" for i in range(len(parents))), parents, (offsets / 1000.0) @ Y_UP_TO_Z_UP.T)
    return Motion(
        positions.astype(np.float32),
        fps=CMU_FPS,
        skeleton=skeleton,
        action=action if action is not None else path.parent.name,
        source=str(path),
        meta={"format": "cmu"},
    )


def cmu_forward_kinematics(data: np.ndarray, parents: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Reference forward kinematics.

    Args:
        data: (T, 117) frames.
        parents: (38,) parent indices.
        offsets: (38, 3) bone offsets, millimetres.
    Returns:
        (T, 38, 3) joint locations, millimetres, in the file's y-up frame.
    """
    T = data.shape[0]
    J = len(parents)
    root_t = data[:, [2, 1, 0]]
    R = [None] * J
    p = np.zeros((T, J, 3))
    for i in range(J):
        rot = expmap_to_matrix(data[:, 3 + 3 * i: 6 + 3 * i])
        if parents[i] < 0:
            R[i] = rot
            p[:, i] = offsets[i] + root_t
        else:
            pr = R[parents[i]]
            p[:, i] = np.einsum("tj,tjk->tk", np.broadcast_to(offsets[i], (T, 3)), pr) + p[:, parents[i]]
            R[i] = rot @ pr
    return p
