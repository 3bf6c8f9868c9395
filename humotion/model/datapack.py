"""Data packs: the clips of one split, resampled at every training speed, in one file.

An accelerator lent for a training run gets the repository and nothing beside it: no
``../shared``. A pack carries what training reads from there, already on the canonical
skeleton and at each rate the windows are cut at, so that machine cuts exactly the windows
this one would (:func:`humotion.model.data.load_windows` with ``data.pack`` set).

    python -m humotion.model.datapack --config humotion/model/configs/cvae_v2.yaml --out .pack/train.npz

Contents (``np.savez_compressed``, no pickled objects): ``positions`` (F, J, 3) float32 and
``mask`` (F, J) bool, every (clip, speed) segment one after the other; ``starts`` (S + 1,)
int64 segment offsets; ``segment_clip`` (S,) int64 and ``segment_speed`` (S,) float64;
``clip_action`` and ``clip_dataset`` (C,) str as the datasets spell them; ``actions`` the
config's train labels (:func:`~humotion.model.data.action_labels`); ``key`` the JSON of the
data settings the pack was made with, checked against the config that reads it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from humotion.errors import InputError
from humotion.fileio import atomic_write
from humotion.model.data import Segment, action_labels, clip_segments, select_clips
from humotion.motion.canonical import CANONICAL
from humotion.motion.motion import Motion

FORMAT = "humotion-datapack-1"
# The data settings that decide a pack's content; a config reading it must agree on them.
KEY_FIELDS = ("root", "datasets", "fps", "min_frames", "max_clips_per_action", "merge_synonyms",
              "holdout_styles", "speeds")


def pack_key(data_cfg: dict, split: str) -> str:
    return json.dumps({"format": FORMAT, "split": split, **{k: data_cfg.get(k) for k in KEY_FIELDS}}, sort_keys=True)


def write_pack(data_cfg: dict, path, split: str = "train") -> Path:
    """Pack the ``split`` clips ``data_cfg`` selects at each of its speeds into ``path``."""
    actions = action_labels(data_cfg)
    clips = select_clips(data_cfg, split, actions)
    speeds = tuple(data_cfg.get("speeds") or (1.0,)) if split == "train" else (1.0,)
    segs = clip_segments(clips, data_cfg, speeds)
    starts = np.cumsum([0] + [s.motion.num_frames for s in segs]).astype(np.int64)
    arrays = {
        "positions": np.concatenate([s.motion.positions for s in segs]).astype(np.float32),
        "mask": np.concatenate([s.motion.mask for s in segs]),
        "starts": starts,
        "segment_clip": np.array([s.clip for s in segs], np.int64),
        "segment_speed": np.array([s.speed for s in segs], np.float64),
        "clip_action": np.array([c.action for c in clips]),
        "clip_dataset": np.array([c.dataset for c in clips]),
        "actions": np.array(actions),
        "key": np.array(pack_key(data_cfg, split)),
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda f: np.savez_compressed(f, **arrays))
    return path


class Pack:
    """A pack read back (no pickles: ``allow_pickle=False``), checked against a data config."""

    def __init__(self, path, data_cfg: dict, split: str):
        self.path = Path(path)
        if not self.path.is_file():
            raise InputError(f"{self.path}: no such data pack (make one with `python -m humotion.model.datapack`)",
                             field="data.pack")
        try:
            z = np.load(self.path, allow_pickle=False)
            self._z = {k: z[k] for k in z.files}
        except Exception as e:  # a truncated or foreign file
            raise InputError(f"{self.path}: not a data pack ({e})", field="data.pack") from None
        missing = {"positions", "mask", "starts", "segment_clip", "segment_speed", "clip_action", "clip_dataset",
                   "actions", "key"} - set(self._z)
        if missing:
            raise InputError(f"{self.path}: not a data pack (no {', '.join(sorted(missing))})", field="data.pack")
        want, have = json.loads(pack_key(data_cfg, split)), json.loads(str(self._z["key"]))
        diff = [k for k in want if want[k] != have.get(k)]
        if diff:
            raise InputError(f"{self.path}: made for other data settings ({', '.join(f'{k}: {have.get(k)!r}' for k in diff)}; "
                             f"this config has {', '.join(f'{k}: {want[k]!r}' for k in diff)})", field="data.pack")
        self.actions = [str(a) for a in self._z["actions"]]

    def segments(self, fps: float) -> list[Segment]:
        """Every (clip, speed) segment as a Motion at ``fps / speed``."""
        z, out = self._z, []
        for s, (ci, speed) in enumerate(zip(z["segment_clip"], z["segment_speed"])):
            a, b = z["starts"][s], z["starts"][s + 1]
            m = Motion(z["positions"][a:b], fps / float(speed), CANONICAL, mask=z["mask"][a:b])
            out.append(Segment(int(ci), str(z["clip_action"][ci]), str(z["clip_dataset"][ci]), float(speed), m))
        return out


def main(argv=None) -> int:
    from humotion.model.config import load_config, validate

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", required=True, help="training config whose data settings to pack")
    ap.add_argument("--out", required=True, help="pack file (.npz)")
    ap.add_argument("--split", default="train", choices=("train", "test", "style"))
    args = ap.parse_args(argv)
    cfg = validate(load_config(args.config), args.config)
    cfg["data"]["pack"] = None
    path = write_pack(cfg["data"], args.out, args.split)
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
