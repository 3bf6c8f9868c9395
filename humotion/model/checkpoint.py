"""Checkpoint files: training state (resume) and the small inference export.

Both are ``torch.save`` dicts written atomically (temp file + rename). An inference export
holds ``format``, ``kind`` ("cvae" or "classifier"), the validated ``config``, the
``actions`` list, the feature ``normalizer`` (mean/std, K = 63) and the network ``state``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import torch

from humotion.errors import ModelError
from humotion.fileio import atomic_write

FORMAT = "humotion-model-1"


def save(obj: dict, path) -> Path:
    """torch.save ``obj`` to ``path`` atomically."""
    path = Path(path)
    atomic_write(path, lambda f: torch.save(obj, f))
    return path


def load(path) -> dict:
    """Read a checkpoint dict (CPU tensors); ModelError naming the file when it is missing or
    not one of ours."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: checkpoint not found")
    try:
        obj = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # noqa: BLE001 - any unpickling failure means a bad file
        raise ModelError(f"{path}: not a readable checkpoint ({type(e).__name__}: {e})") from None
    if not isinstance(obj, dict) or "kind" not in obj:
        raise ModelError(f"{path}: not a humotion checkpoint")
    return obj


def sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
