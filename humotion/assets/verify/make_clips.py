"""Make the small motions `humotion robot-config ROBOT.xml --verify` retargets (run once; the
.npz files beside this script are its output and ship with the package).

stand, t-pose, arms-up and bow are synthesized from the bundled pose library
(:mod:`humotion.motion.poses`): 1 s standing, 1 s easing into the pose bone by bone (arms up by
way of the T-pose, as a person raises them), 1 s holding it, at 30 frames/s. walk is the first 2 s of a Bandai Namco walk (../shared, needed here only), mapped to
the canonical skeleton.

    python humotion/assets/verify/make_clips.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humotion.motion.canonical import CANONICAL, to_canonical
from humotion.motion.datasets import shared_root
from humotion.motion.io import load_motion, save_motion
from humotion.motion.motion import Motion
from humotion.motion.poses import pose

HERE = Path(__file__).resolve().parent
FPS = 30.0
POSES = {"stand": (), "t-pose": (), "arms-up": ("t-pose",), "bow": ()}  # pose -> the poses on the way
WALK = "bandai-namco-1/data/dataset-1_walk_normal_001.bvh"


def blend(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """(21, 3) canonical pose between ``a`` (s = 0) and ``b`` (s = 1), bone by bone: each bone's
    direction turns (normalised lerp) and its length is kept, so a raised arm swings up instead
    of folding through the shoulder as a lerp of positions would."""
    out = np.zeros_like(a)
    for j, parent in enumerate(CANONICAL.parents):
        if parent < 0:
            out[j] = (1 - s) * a[j] + s * b[j]
            continue
        da, db = a[j] - a[parent], b[j] - b[parent]
        v = (1 - s) * da + s * db
        length = (1 - s) * np.linalg.norm(da) + s * np.linalg.norm(db)
        out[j] = out[parent] + (length * v / np.linalg.norm(v) if np.linalg.norm(v) > 1e-9 else v)
    return out


def pose_clip(name: str, via: tuple[str, ...] = (), ease_s: float = 1.0, hold_s: float = 1.0) -> Motion:
    """Stand ``hold_s``, ease through ``via`` into pose ``name`` (``ease_s`` per leg), hold it."""
    keys = [pose(k).astype(np.float64) for k in ("stand", *via, name)]
    hold, ease = int(round(hold_s * FPS)), int(round(ease_s * FPS))
    frames = [keys[0]] * hold
    for a, b in zip(keys[:-1], keys[1:]):
        s = np.linspace(0.0, 1.0, ease + 1)[1:]
        frames += [blend(a, b, x) for x in 3 * s**2 - 2 * s**3]
    frames += [keys[-1]] * hold
    return Motion(np.array(frames), FPS, CANONICAL, action=name, source=f"humotion verify: {name}")


def walk_clip(seconds: float = 2.0) -> Motion:
    root = shared_root()
    if root is None:
        raise SystemExit("../shared absent: the walk clip is made from its Bandai Namco walk")
    canon = to_canonical(load_motion(root / "data" / WALK))
    clip = canon.slice(0, int(round(seconds * canon.fps)))
    return Motion(clip.positions, clip.fps, CANONICAL, mask=clip.mask, action="walk",
                  source=f"humotion verify: walk (first {seconds:g} s of {WALK})")


def main() -> None:
    for name, via in POSES.items():
        print("wrote", save_motion(pose_clip(name, via), HERE / f"{name}.npz"))
    print("wrote", save_motion(walk_clip(), HERE / "walk.npz"))


if __name__ == "__main__":
    main()
