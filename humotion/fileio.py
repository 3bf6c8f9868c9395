"""Small file helpers shared by every stage: atomic writes, so nothing is left half-written."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def atomic_write(path, write, mode: str = "wb") -> None:
    """Call ``write(fileobj)`` on a temp file beside ``path``, then rename it into place,
    so a reader never sees a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_json(path, obj) -> Path:
    """Write ``obj`` as indented JSON atomically."""
    path = Path(path)
    atomic_write(path, lambda f: f.write(json.dumps(obj, indent=2, default=json_default) + "\n"), mode="w")
    return path


def write_text(path, text: str) -> Path:
    path = Path(path)
    atomic_write(path, lambda f: f.write(text), mode="w")
    return path


def json_default(o):
    """``json.dumps(default=...)`` for numpy scalars and arrays, paths and objects with to_dict()."""
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    if hasattr(o, "to_dict"):
        return o.to_dict()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
