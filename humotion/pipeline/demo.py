"""``humotion demo``: the pipeline on bundled files. Grows as the stages land."""

from __future__ import annotations

from pathlib import Path

from humotion.motion.canonical import CANONICAL_JOINTS


def demo(out) -> int:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"canonical skeleton: {len(CANONICAL_JOINTS)} joints")
    print(f"output folder: {out.resolve()}")
    return 0
