"""Data-layer commands: ``humotion info`` and ``humotion inspect``."""

from __future__ import annotations

import argparse
import importlib.metadata
from pathlib import Path

import numpy as np

ASSETS = Path(__file__).resolve().parents[1] / "assets"


def register(sub) -> None:
    p = sub.add_parser(
        "info",
        help="versions, bundled robots and model, and whether ../shared data is present",
        description="Print what this installation has: package versions, bundled robots and checkpoint.\n\n"
        "example: humotion info",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.set_defaults(func=run_info)
    p = sub.add_parser(
        "inspect",
        help="read a motion file (BVH, CMU .txt, Motion .npz) and summarise it",
        description="Read a motion file and print frames, rate, duration, joints and height.\n\n"
        "example: humotion inspect walk.bvh --unit-scale 0.01",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", help="a .bvh, CMU benchmark .txt or humotion Motion .npz file")
    p.add_argument("--unit-scale", type=float, default=None,
                   help="BVH: metres per file unit (default: from the figure's height: <3 m, <300 cm, else mm)")
    p.add_argument("--raw", action="store_true", help="keep the file's own skeleton instead of the canonical one")
    p.set_defaults(func=run_inspect)


def run_info(args) -> int:
    from humotion import __version__
    from humotion.motion.datasets import shared_root

    print(f"humotion {__version__}")
    for dist in ("numpy", "torch", "mujoco", "mink", "dynamixel-sdk"):
        try:
            print(f"  {dist:14s} {importlib.metadata.version(dist)}")
        except importlib.metadata.PackageNotFoundError:
            print(f"  {dist:14s} not installed")
    robots = sorted(p.name for p in (ASSETS / "robots").glob("*") if p.is_dir()) if (ASSETS / "robots").is_dir() else []
    print(f"robot configs: {', '.join(robots) or 'none'}")
    ckpt = ASSETS / "model" / "cvae.pt"
    print(f"model checkpoint: {ckpt if ckpt.exists() else 'not bundled'}")
    root = shared_root()
    print(f"shared data: {root if root else 'absent (tests that need it are skipped)'}")
    return 0


def run_inspect(args) -> int:
    from humotion.motion.io import load_motion

    m = load_motion(args.file, canonical=not args.raw, unit_scale=args.unit_scale)
    z = m.positions[..., 2][m.mask]
    print(f"{args.file}")
    print(f"  frames {m.num_frames} at {m.fps:g} fps = {m.duration:.2f} s, action {m.action or '-'}")
    print(f"  joints {m.skeleton.num_joints}: {', '.join(m.skeleton.names)}")
    missing = [n for n, k in zip(m.skeleton.names, m.mask.any(axis=0)) if not k]
    print(f"  missing joints: {', '.join(missing) or 'none'}")
    print(f"  height range z {np.min(z):.3f} .. {np.max(z):.3f} m")
    return 0
