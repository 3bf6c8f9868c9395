"""One entry point to read any supported motion file: :func:`load_motion`.

Formats by extension: ``.bvh`` (BVH), ``.txt`` (CMU benchmark exp-map text), ``.npz`` (a
Motion saved by :func:`save_motion`, e.g. the model's output).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from humotion import limits
from humotion.errors import InputError
from humotion.fileio import atomic_write, input_file, load_npz
from humotion.motion.canonical import to_canonical
from humotion.motion.motion import Motion
from humotion.motion.skeleton import Skeleton

MOTION_SUFFIXES = (".bvh", ".txt", ".npz")


def load_motion(path, *, canonical: bool = True, unit_scale: float | None = None, action: str | None = None) -> Motion:
    """Read a motion file.

    Args:
        path: .bvh, CMU .txt, or a Motion .npz.
        canonical: map onto the 21-joint canonical skeleton (default).
        unit_scale: metres per file unit for BVH (None: the stated extent rule).
        action: action label to attach (default: what the file or its folder says).
    Returns:
        Motion, positions (T, J, 3) float32 metres, z-up, +x forward.
    """
    from humotion.motion.bvh import read_bvh
    from humotion.motion.cmu import read_cmu

    path = Path(path)
    suffix = path.suffix.lower()
    # a regular file within the size limit, before any reader opens it (never /dev/zero or a pipe)
    input_file(path, max_bytes=limits.MAX_NPZ_BYTES if suffix == ".npz" else limits.MAX_MOTION_FILE_BYTES)
    if suffix == ".bvh":
        motion = read_bvh(path, unit_scale=unit_scale, action=action or _bandai_label(path))
    elif suffix == ".txt":
        motion = read_cmu(path, action=action)
    elif suffix == ".npz":
        motion = read_motion_npz(path)
        if action:
            motion.action = action
    else:
        raise InputError(f"unknown motion format {suffix!r}; supported: {', '.join(MOTION_SUFFIXES)}", path=path)
    if not canonical:
        return motion
    try:
        return to_canonical(motion)
    except InputError as e:
        if e.path is not None:
            raise
        raise InputError(e.reason, path=path, field=e.field) from None


def _bandai_label(path: Path) -> str | None:
    """Content label from a Bandai Namco file name ``dataset-N_<content>_<style>_<id>.bvh``."""
    parts = path.stem.split("_")
    return parts[1] if len(parts) == 4 and parts[0].startswith("dataset-") else None


def save_motion(motion: Motion, path) -> Path:
    """Write a Motion as ``.npz`` atomically (positions, mask, fps, skeleton, action, source)."""
    arrays = {
        "kind": np.array("humotion.Motion"),
        "positions": motion.positions,
        "mask": motion.mask,
        "fps": np.float64(motion.fps),
        "joint_names": np.array(motion.skeleton.names),
        "parents": motion.skeleton.parents,
        "offsets": motion.skeleton.offsets,
        "action": np.array(motion.action or ""),
        "source": np.array(motion.source),
        "meta_json": np.array(json.dumps(motion.meta, default=str)),
    }
    atomic_write(path, lambda f: np.savez(f, **arrays))
    return Path(path)


def read_motion_npz(path) -> Motion:
    """A Motion saved by :func:`save_motion` (sizes and rate checked: :mod:`humotion.limits`)."""
    path = Path(path)
    z = load_npz(path)
    try:
        if "positions" not in z:
            raise InputError("not a humotion Motion .npz (no 'positions')", path=path)
        fps = limits.check_fps(float(z["fps"]), path=path, field="fps")
        limits.check_frames(len(z["positions"]), path=path, field="positions")
        sk = Skeleton(tuple(str(n) for n in z["joint_names"]), z["parents"], z["offsets"])
        return Motion(
            z["positions"],
            fps,
            sk,
            action=str(z["action"]) or None,
            mask=z["mask"],
            source=str(path),
            meta=json.loads(str(z["meta_json"])) if "meta_json" in z else {},
        )
    except InputError as e:
        if e.path is None:
            raise InputError(e.reason, path=path, field=e.field) from None
        raise
    except KeyError as e:
        raise InputError(f"not a humotion Motion .npz (no {e.args[0]!r} array)", path=path) from None
    except (ValueError, TypeError, IndexError, RecursionError) as e:
        raise InputError(f"not a humotion Motion .npz ({type(e).__name__}: {e})", path=path) from None
