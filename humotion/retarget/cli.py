"""Retarget commands: ``humotion retarget`` and ``humotion robot-config``."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from humotion.errors import InputError


def register(sub) -> None:
    p = sub.add_parser(
        "retarget",
        help="retarget a motion file (or a folder of them) onto a robot MJCF with mink IK",
        description="Retarget human joint locations onto a robot with IK (joint, speed, self-collision and\n"
        "floor limits on). Writes DIR/robot_motion.npz, DIR/robot_motion.csv, DIR/retarget_metrics.json;\n"
        "for a folder, one sub-folder per clip, clips in parallel worker processes.\n\n"
        "examples:\n  humotion retarget walk.bvh --robot humo20 --out out/walk\n"
        "  humotion retarget ../shared/data/cmu/test --robot g1 --out out/cmu --workers 2\n"
        "  humotion retarget clip.bvh --robot my_robot.xml --config my_robot.yaml --out out/clip",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("motion", help="a .bvh, CMU .txt or Motion .npz file, or a folder of them")
    p.add_argument("--robot", default="humo20", help="humo20, op3, g1, or an MJCF path (default: humo20)")
    p.add_argument("--config", default=None, help="robot config YAML (default: the bundled one for a known name)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--workers", type=int, default=None, help="worker processes for a folder (default: CPU count)")
    p.add_argument("--playback", action="store_true",
                   help="for a motion the robot will play: the config's playback speed and acceleration limits "
                        "(torque left to move the load; humotion plan uses them) instead of the servo's speeds")
    p.set_defaults(func=run_retarget)

    p = sub.add_parser(
        "robot-config",
        help="propose a retarget config YAML from an MJCF's body names and tree",
        description="Read an MJCF and print (or write) a retarget config proposal: root body, which body\n"
        "follows which human joint, feet and their geoms, leg-vs-leg collision pairs. Review it, then\n"
        "pass it with --config.\n\nexample: humotion robot-config robot.xml --out robot.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("mjcf", help="the robot's MJCF file")
    p.add_argument("--out", default=None, help="write the YAML here (default: print it)")
    p.set_defaults(func=run_robot_config)


def _clips(folder: Path) -> list[Path]:
    from humotion.motion.io import MOTION_SUFFIXES

    return sorted(p for p in folder.rglob("*") if p.suffix.lower() in MOTION_SUFFIXES and p.is_file())


_WORKER = {}


def _init_worker(robot, config, playback):
    from humotion.retarget.ik import IkOptions
    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.robots import load_robot

    _WORKER["r"] = Retargeter(load_robot(robot, config), IkOptions(playback=playback))


def _run_one(job):
    from humotion.motion.io import load_motion
    from humotion.retarget.output import write_result

    path, out = job
    try:
        result = _WORKER["r"](load_motion(path))
        write_result(result, out)
        return str(path), None
    except InputError as e:
        return str(path), str(e)


def run_retarget(args) -> int:
    from humotion.motion.io import load_motion
    from humotion.retarget.ik import IkOptions
    from humotion.retarget.output import write_result
    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.robots import load_robot

    src = Path(args.motion)
    if not src.exists():
        raise InputError("no such file or folder", path=src)
    robot = load_robot(args.robot, args.config)  # fail early on a bad robot/config
    if src.is_file():
        result = Retargeter(robot, IkOptions(playback=args.playback))(load_motion(src))
        metrics = write_result(result, args.out)
        print(f"{src.name}: {metrics['frames']} frames onto {robot.name} at {metrics['frames_per_second']:.0f} frames/s; "
              f"hand error {metrics['hand_error_mean_mm']:.1f} mm, limit violations {metrics['joint_limit_violations']}, "
              f"velocity violations {metrics['velocity_limit_violations']}, self-collision frames "
              f"{metrics['self_collision_frames']}, foot sliding {metrics['foot_sliding_mean_mm_per_frame']:.2f} mm/frame")
        print(f"wrote {Path(args.out) / 'robot_motion.npz'}, robot_motion.csv, retarget_metrics.json")
        return 0
    clips = _clips(src)
    if not clips:
        raise InputError("no motion files (.bvh, .txt, .npz) in this folder", path=src)
    from multiprocessing import get_context

    from tqdm import tqdm

    out = Path(args.out)
    jobs = [(c, out / c.relative_to(src).with_suffix("")) for c in clips]
    workers = max(1, min(args.workers or os.cpu_count() or 1, len(jobs)))
    failed = []
    with get_context("spawn").Pool(workers, initializer=_init_worker, initargs=(args.robot, args.config, args.playback)) as pool:
        for path, err in tqdm(pool.imap_unordered(_run_one, jobs), total=len(jobs), desc=f"retarget -> {robot.name}",
                              unit="clip"):
            if err:
                failed.append((path, err))
    for path, err in failed:
        print(f"skipped {path}: {err}")
    print(f"retargeted {len(jobs) - len(failed)} of {len(jobs)} clips into {out}")
    return 2 if failed and len(failed) == len(jobs) else 0


def run_robot_config(args) -> int:
    from humotion.fileio import write_text
    from humotion.retarget.propose import propose_config

    text = propose_config(args.mjcf)
    if args.out:
        write_text(args.out, text)
        print(f"wrote {args.out}; review it, then: humotion retarget CLIP --robot {args.mjcf} --config {args.out} --out DIR")
    else:
        print(text, end="")
    return 0
