"""An index over the real mocap in ``../shared/data`` with action labels and a train/test split.

Sets: the CMU-Mocap benchmark (``cmu``), Bandai Namco datasets 1 and 2 (``bandai1``,
``bandai2``).

Split, by file, deterministic:

* CMU: the benchmark's own ``train``/``test`` folders. ``walking_extra`` files count as
  ``walking``. Where an action has no test file here (basketball_signal, directing_traffic:
  their test files are absent), the last 20 % of frames of its last train file (by name) is
  held out as test; where it has no train file (washwindow: all train files are absent), the
  first 80 % of its test file trains and the last 20 % tests. Such a clip carries a
  ``frames`` fraction range.
* Bandai Namco: per content label, files sorted by name, every 5th (index 4, 9, ...) is test,
  the rest train; a content with a single file is train only.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

from humotion.errors import ConfigError, InputError
from humotion.motion.motion import Motion

HOLDOUT = 0.2
_BANDAI = re.compile(r"dataset-(\d)_(?P<content>[a-z-]+)_(?P<style>[a-z-]+)_(?P<id>\d+)\.bvh$")


@dataclass(frozen=True)
class Clip:
    """One file (or part of one) of the index.

    Attributes:
        path: the file.
        dataset: "cmu", "bandai1" or "bandai2".
        action: action label (CMU folder name; Bandai content label).
        style: Bandai style label, "" for CMU.
        split: "train" or "test".
        frames: (start, stop) fractions of the clip this entry covers.
    """

    path: Path
    dataset: str
    action: str
    style: str
    split: str
    frames: tuple[float, float] = (0.0, 1.0)

    @property
    def name(self) -> str:
        part = "" if self.frames == (0.0, 1.0) else f"[{self.frames[0]:.1f}:{self.frames[1]:.1f}]"
        return f"{self.dataset}/{self.path.stem}{part}"


SHARED_ENV = "HUMOTION_SHARED"


def shared_root() -> Path | None:
    """The shared folder of real mocap and robots: ``$HUMOTION_SHARED`` when it is set, else
    ``../shared`` beside the repository checkout (or the working directory); None when absent.

    Raises:
        ConfigError: ``$HUMOTION_SHARED`` is set but is not a folder holding ``data/`` (a wrong
            setting is an error, never a silent fall back to ``../shared``).
    """
    import os

    env = os.environ.get(SHARED_ENV)
    if env:
        root = Path(env)
        if not root.is_dir():
            raise ConfigError(f"not a folder (unset ${SHARED_ENV} to use ../shared)", path=env, field=SHARED_ENV)
        if not (root / "data").is_dir():
            raise ConfigError(f"no data/ folder here: the shared folder holds data/ and robots/ (unset "
                              f"${SHARED_ENV} to use ../shared)", path=env, field=SHARED_ENV)
        return root
    here = Path(__file__).resolve()
    for c in [p / "shared" for p in here.parents[2:4]] + [Path.cwd().parent / "shared"]:
        if (c / "data").is_dir():
            return c
    return None


def shared_data_root() -> Path | None:
    root = shared_root()
    return None if root is None else root / "data"


def index_clips(root=None, datasets=("cmu", "bandai1", "bandai2")) -> list[Clip]:
    """Every clip under ``root`` (default: ``../shared/data``), with labels and split."""
    root = Path(root) if root is not None else shared_data_root()
    if root is None or not root.is_dir():
        raise InputError("mocap data folder not found (expected ../shared/data or $HUMOTION_SHARED/data)", path=root)
    clips: list[Clip] = []
    if "cmu" in datasets and (root / "cmu").is_dir():
        clips += _index_cmu(root / "cmu")
    for n in (1, 2):
        if f"bandai{n}" in datasets and (root / f"bandai-namco-{n}").is_dir():
            clips += _index_bandai(root / f"bandai-namco-{n}", f"bandai{n}")
    return clips


def _index_cmu(root: Path) -> list[Clip]:
    files: dict[str, dict[str, list[Path]]] = {}
    for split in ("train", "test"):
        for f in sorted((root / split).glob("*/*.txt")):
            action = "walking" if f.parent.name == "walking_extra" else f.parent.name
            files.setdefault(action, {"train": [], "test": []})[split].append(f)
    clips = []
    for action, by_split in sorted(files.items()):
        train, test = by_split["train"], by_split["test"]
        if train and not test:
            *rest, last = train
            clips += [Clip(f, "cmu", action, "", "train") for f in rest]
            clips += [Clip(last, "cmu", action, "", "train", (0.0, 1 - HOLDOUT)), Clip(last, "cmu", action, "", "test", (1 - HOLDOUT, 1.0))]
        elif test and not train:
            *rest, last = test
            clips += [Clip(f, "cmu", action, "", "test") for f in rest]
            clips += [Clip(last, "cmu", action, "", "train", (0.0, 1 - HOLDOUT)), Clip(last, "cmu", action, "", "test", (1 - HOLDOUT, 1.0))]
        else:
            clips += [Clip(f, "cmu", action, "", "train") for f in train] + [Clip(f, "cmu", action, "", "test") for f in test]
    return clips


def _index_bandai(root: Path, name: str) -> list[Clip]:
    by_content: dict[str, list[tuple[Path, str]]] = {}
    contents = _labels(root / "cfg" / "content_label.txt")
    styles = _labels(root / "cfg" / "style_label.txt")
    for f in sorted((root / "data").glob("*.bvh")):
        m = _BANDAI.search(f.name)
        content, style = (m["content"], m["style"]) if m else (f.stem, "")
        label_file = f.with_suffix(".json")
        if label_file.exists():
            try:
                d = json.loads(label_file.read_text())
                content, style = contents[int(d["content"])], styles[int(d["style"])]
            except (ValueError, KeyError, IndexError) as e:
                raise InputError(f"bad label file ({e})", path=label_file) from None
        by_content.setdefault(content, []).append((f, style))
    clips = []
    for content, items in sorted(by_content.items()):
        for k, (f, style) in enumerate(items):
            split = "test" if (k % 5 == 4 and len(items) > 1) else "train"
            clips.append(Clip(f, name, content, style, split))
    return clips


def _labels(path: Path) -> list[str]:
    """Label names without the ``dataset-N_`` prefix, in file order."""
    if not path.exists():
        return []
    return [re.sub(r"^dataset-\d_", "", line.strip()) for line in path.read_text().splitlines() if line.strip()]


def load_clip(clip: Clip, *, canonical: bool = True) -> Motion:
    """Read a clip (its frame range only) as a Motion with its action label."""
    from humotion.motion.io import load_motion

    motion = load_motion(clip.path, canonical=canonical, action=clip.action)
    if clip.frames != (0.0, 1.0):
        T = motion.num_frames
        motion = motion.slice(int(round(clip.frames[0] * T)), int(round(clip.frames[1] * T)))
    motion.meta["clip"] = clip.name
    motion.meta["style"] = clip.style
    return motion
