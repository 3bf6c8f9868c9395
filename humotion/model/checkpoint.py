"""Checkpoint files: training state (resume) and the small inference export.

Both are ``torch.save`` dicts written atomically (temp file + rename). An inference export
holds ``format``, ``kind`` ("cvae" or "classifier"), the validated ``config``, the
``actions`` list, the feature ``normalizer`` (mean/std, K = 63) and the network ``state``.

A checkpoint holds plain data only (dicts, lists, tuples, strings, numbers, tensors), so it
loads with ``torch.load(weights_only=True)``, which builds nothing else: a ``.pt`` whose pickle
would call a function (``os.system``, ...) is refused, not run. :func:`save` converts what it
is given (a config's YAML mappings, paths, numpy values) to such data first.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from pathlib import Path

import numpy as np
import torch

from humotion import limits
from humotion.errors import InputError, ModelError
from humotion.fileio import atomic_write, input_file

FORMAT = "humotion-model-1"


def plain(obj):
    """``obj`` as data ``torch.load(weights_only=True)`` reads: dict subclasses become dicts
    (a state dict's OrderedDict stays), paths strings, numpy values Python numbers / tensors.

    Raises:
        TypeError for anything else (it would need code to rebuild).
    """
    if isinstance(obj, torch.Tensor) or obj is None or isinstance(obj, (bool, int, float, str, bytes)):
        return obj
    if isinstance(obj, OrderedDict):
        return OrderedDict((k, plain(v)) for k, v in obj.items())
    if isinstance(obj, dict):
        return {plain(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(plain(v) for v in obj)
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(obj))
    raise TypeError(f"a checkpoint holds plain data only, not {type(obj).__name__}")


def save(obj: dict, path) -> Path:
    """torch.save ``obj`` (as :func:`plain` data) to ``path`` atomically."""
    path = Path(path)
    data = plain(obj)
    atomic_write(path, lambda f: torch.save(data, f))
    return path


def load(path) -> dict:
    """Read a checkpoint dict (CPU tensors) with ``weights_only=True``; ModelError naming the
    file when it is missing, not a regular file, too large, would run code or is not ours."""
    path = Path(path)
    try:
        input_file(path, max_bytes=limits.MAX_CHECKPOINT_BYTES)
    except InputError as e:
        raise ModelError(f"{path}: checkpoint not found" if e.reason == "no such file" else str(e)) from None
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - any unpickling failure means a bad file
        raise ModelError(f"{path}: not a readable checkpoint, or one that would run code when loaded "
                         f"({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})") from None
    if not isinstance(obj, dict) or "kind" not in obj:
        raise ModelError(f"{path}: not a humotion checkpoint")
    return obj


def sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
