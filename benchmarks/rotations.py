"""Rotation conversions: the hand-written numpy paths against scipy's ``Rotation``, in one process.

    python benchmarks/rotations.py [--repeat 7]

For each conversion ``humotion.motion.rotations`` offers, times the hand-written numpy version
(kept here as the baseline where the module now calls scipy) and
``scipy.spatial.transform.Rotation`` at the sizes the callers use: 1 rotation (a key pose,
``retarget.keyposes``), 8 (one frame's IK targets, ``retarget.ik``) and 3000 (a clip's targets
or a CMU joint channel, ``retarget.targets``, ``motion.cmu``). Prints the best of ``--repeat``
runs per call (the two taking turns, so both see the same load on a shared machine) and the
ratio scipy / hand-written: above 1 the hand-written path is faster. The module keeps a
hand-written path only where it is faster at every size.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial.transform import Rotation

from humotion.motion import rotations

SIZES = (1, 8, 3000)


# -- the baselines: humotion.motion.rotations before issue 15 (only those the module dropped) --

def hand_axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(c), np.zeros_like(c)
    rows = {"X": [[one, zero, zero], [zero, c, -s], [zero, s, c]],
            "Y": [[c, zero, s], [zero, one, zero], [-s, zero, c]],
            "Z": [[c, -s, zero], [s, c, zero], [zero, zero, one]]}[axis]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def hand_expmap_to_matrix(r: np.ndarray) -> np.ndarray:
    r = np.asarray(r, np.float64)
    theta = np.linalg.norm(r, axis=-1, keepdims=True)
    k = np.divide(r, theta, out=np.zeros_like(r), where=theta > 1e-12)
    K = np.zeros(r.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -k[..., 2], k[..., 1]
    K[..., 1, 0], K[..., 1, 2] = k[..., 2], -k[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -k[..., 1], k[..., 0]
    th = theta[..., None]
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * (K @ K)


def hand_matrix_from_quat(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], axis=1).reshape(-1, 3, 3)


def scipy_quat_from_matrix(R: np.ndarray) -> np.ndarray:
    q = Rotation.from_matrix(np.asarray(R, float).reshape(-1, 3, 3)).as_quat()[:, [3, 0, 1, 2]]
    return q * np.where(q[:, :1] < 0, -1.0, 1.0)


def _once(f, calls: int) -> float:
    t = time.perf_counter()
    for _ in range(calls):
        f()
    return (time.perf_counter() - t) / calls


def cases(n: int):
    """(name, hand-written, scipy) callables on ``n`` random rotations."""
    R = Rotation.random(n, random_state=0)
    M, q, rv = R.as_matrix(), R.as_quat()[:, [3, 0, 1, 2]], R.as_rotvec()
    a = rv[:, 0]
    return [
        ("axis_rotation", lambda: hand_axis_rotation("Y", a), lambda: rotations.axis_rotation("Y", a)),
        ("expmap_to_matrix", lambda: hand_expmap_to_matrix(rv), lambda: rotations.expmap_to_matrix(rv)),
        ("matrix_from_quat", lambda: hand_matrix_from_quat(q), lambda: rotations.matrix_from_quat(q)),
        ("quat_from_matrix", lambda: rotations.quat_from_matrix(M), lambda: scipy_quat_from_matrix(M)),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    print(f"{'function':18s} {'N':>5s} {'hand-written':>14s} {'scipy':>10s} {'scipy/hand':>11s}")
    for n in SIZES:
        calls = 2000 if n < 100 else 200
        for name, hand, sp in cases(n):
            th, ts = [], []
            for _ in range(args.repeat):  # taking turns
                th.append(_once(hand, calls))
                ts.append(_once(sp, calls))
            h, s = min(th), min(ts)
            print(f"{name:18s} {n:5d} {h * 1e6:11.1f} us {s * 1e6:7.1f} us {s / h:11.2f}")


if __name__ == "__main__":
    main()
