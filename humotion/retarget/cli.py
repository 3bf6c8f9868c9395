"""Retarget commands: ``humotion retarget`` and ``humotion robot-config``."""

from __future__ import annotations

import argparse
from pathlib import Path

from humotion.errors import InputError


def register(sub) -> None:
    p = sub.add_parser(
        "retarget",
        help="retarget a motion file (or a folder of them) onto a robot MJCF with mink IK",
        description="Retarget human joint locations onto a robot with IK (joint, speed, self-collision and\n"
        "floor limits on). Writes DIR/robot_motion.npz, DIR/robot_motion.csv, DIR/retarget_metrics.json.\n"
        "A folder is a batch: one output folder per clip (--recursive: the whole tree, mirrored), in\n"
        "parallel workers (local processes, or a Ray cluster with --engine ray), one progress bar,\n"
        "DIR/manifest.csv with each clip's status (ok / failed / skipped) and metrics. A re-run skips\n"
        "the clips that are complete. Exit 0 when no clip failed, 1 when some did, 2 when all did (one\n"
        "file with --check: 1 when it fails the physics check).\n\n"
        "examples:\n  humotion retarget walk.bvh --robot humo20 --out out/walk\n"
        "  humotion retarget ../shared/data/cmu/test --recursive --robot g1 --out out/cmu --workers 2\n"
        "  humotion retarget ../shared/data/cmu/test --recursive --out out/cmu-ray --check --engine ray\n"
        "  humotion retarget clip.bvh --robot my_robot.xml --config my_robot.yaml --out out/clip",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("motion", help="a .bvh, CMU .txt or Motion .npz file, or a folder of them")
    p.add_argument("--robot", default="humo20", help="humo20, op3, g1, or an MJCF path (default: humo20)")
    p.add_argument("--config", default=None, help="robot config YAML (default: the bundled one for a known name)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--playback", action="store_true",
                   help="for a motion the robot will play: the config's playback speed and acceleration limits "
                        "(torque left to move the load; humotion plan uses them) instead of the servo's speeds")
    p.add_argument("--check", action="store_true",
                   help="also run the physics check on each clip: DIR/validation.json, the verdict in the manifest")
    p.add_argument("--recursive", action="store_true", help="a folder: its sub-folders too, the tree mirrored")
    p.add_argument("--engine", choices=("local", "ray"), default="local",
                   help="where a folder's clips run: local worker processes, or Ray (pip install 'humotion[ray]') "
                        "(default: local)")
    p.add_argument("--address", default=None,
                   help="with --engine ray: the cluster to join (auto, HOST:6379, ray://HOST:10001; "
                        "default: $RAY_ADDRESS, else the Ray last started on this machine, else a new one)")
    p.add_argument("--workers", type=int, default=None,
                   help="parallel workers for a folder (default: the CPUs of this machine, or of the Ray cluster)")
    p.set_defaults(func=run_retarget)

    p = sub.add_parser(
        "robot-config",
        help="propose a retarget config YAML from an MJCF's kinematic tree and geometry",
        description="Read an MJCF and print (or write) a retarget config proposal from its tree and geometry\n"
        "(names are hints only): limbs, head, spine, soles, collision pairs, the frame rotation of a\n"
        "y-up or backwards model, a standing reference pose, position servos for motor-driven joints.\n"
        "It loads as is with --config.\n\n"
        "--verify retargets the bundled stand, T-pose, arms up, bow and a 2 s walk with the proposal (or\n"
        "--config), checks each in physics and prints a sanity table: trunk within 10 deg of the human's,\n"
        "feet held on the floor, arms within 15 deg of the human's, no self-collision over all geom pairs,\n"
        "every joint's torque compared, the still poses passing the physics check. Exit 0 when all pass,\n"
        "1 when some fail (each failure says what to change in the config).\n\n"
        "examples:\n  humotion robot-config robot.xml --out robot.yaml\n"
        "  humotion robot-config robot.xml --out robot.yaml --verify\n"
        "  humotion robot-config robot.xml --config robot.yaml --verify",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("mjcf", help="the robot's MJCF file")
    p.add_argument("--out", default=None, help="write the YAML here (default: print it; with --verify: not written)")
    p.add_argument("--verify", action="store_true",
                   help="retarget and physics-check the bundled verify motions with the config; exit 1 if any fails")
    p.add_argument("--config", default=None, help="with --verify: verify this config instead of a fresh proposal")
    p.set_defaults(func=run_robot_config)


def run_retarget(args) -> int:
    from humotion.retarget.batch import BatchSettings, absolute_if_path
    from humotion.retarget.robots import load_robot

    src = Path(args.motion)
    if not src.exists():
        raise InputError("no such file or folder", path=src)
    if args.address and args.engine != "ray":
        raise InputError("--address is for --engine ray", field="--address")
    if src.is_file() and (args.recursive or args.engine != "local" or args.workers):
        raise InputError("--recursive, --engine and --workers are for a folder", path=src)
    engine = _engine(args) if src.is_dir() else None  # before the robot: a missing Ray is said at once
    robot = load_robot(args.robot, args.config)  # fail early on a bad robot/config
    from humotion.fileio import prepare_out_dir

    prepare_out_dir(args.out)
    settings = BatchSettings(robot=absolute_if_path(args.robot), config=absolute_if_path(args.config),
                             playback=args.playback, check=args.check)
    if engine is None:
        return _retarget_file(src, robot, settings, Path(args.out))
    return _retarget_folder(src, settings, engine, Path(args.out), args.recursive)


def _engine(args):
    from humotion.retarget.batch import LocalEngine, RayEngine

    if args.engine == "ray":
        return RayEngine(args.workers, args.address)
    return LocalEngine(args.workers)


def _retarget_file(src: Path, robot, settings, out: Path) -> int:
    from humotion.fileio import prepare_out_dir
    from humotion.motion.io import load_motion
    from humotion.retarget.batch import ClipRunner

    motion = load_motion(src)
    with prepare_out_dir(out):
        metrics, validation = ClipRunner(settings, robot).write(motion, out)
    from humotion.retarget.metrics import format_metric as fm

    print(f"{src.name}: {metrics['frames']} frames onto {robot.name} at {metrics['frames_per_second']:.0f} frames/s; "
          f"hand error {fm(metrics, 'hand_error_mean_mm', '.1f', 'mm')}, limit violations "
          f"{metrics['joint_limit_violations']}, velocity violations {fm(metrics, 'velocity_limit_violations', 'd')}, "
          f"self-collision frames {fm(metrics, 'self_collision_frames', 'd')}, "
          f"foot sliding {fm(metrics, 'foot_sliding_mean_mm_per_frame', '.2f', 'mm/frame')}")
    if validation is not None:
        print(f"physics check: {'PASSED' if validation['passed'] else 'FAILED'}")
        for reason in validation["reasons"]:
            print(f"  - {reason}")
    extra = ", validation.json" if validation is not None else ""
    print(f"wrote {out / 'robot_motion.npz'}, robot_motion.csv, retarget_metrics.json{extra}")
    return 1 if validation is not None and not validation["passed"] else 0


def _retarget_folder(src: Path, settings, engine, out: Path, recursive: bool) -> int:
    from humotion.retarget.batch import run_batch

    report = run_batch(src, out, settings, engine, recursive=recursive)
    for row in report.rows:
        if row["status"] == "failed":
            print(f"failed {row['clip']}: {row['error']}")
    ok, failed, skipped = (report.count(s) for s in ("ok", "failed", "skipped"))
    line = f"retargeted {ok} of {len(report.rows)} clips into {out} ({skipped} already complete, {failed} failed)"
    if settings.check:
        checked = [r for r in report.rows if r["check"] in ("passed", "failed")]
        line += f"; physics check passed {sum(r['check'] == 'passed' for r in checked)} of {len(checked)}"
    print(line)
    print(f"wrote {report.manifest}")
    if not failed:
        return 0
    return 2 if failed == len(report.rows) else 1


def run_robot_config(args) -> int:
    from humotion.fileio import check_writable_file, write_text

    if args.config and not args.verify:
        raise InputError("--config is for --verify (without it, robot-config proposes a config)", field="--config")
    if args.config and args.out:
        raise InputError("--out writes a proposal; with --config there is none to write", field="--out")
    if args.out:
        check_writable_file(args.out, field="--out")
    config = args.config
    if config is None:
        from humotion.retarget.propose import WARNING, propose_config

        text = propose_config(args.mjcf)
        if args.out:
            write_text(args.out, text)
            print(f"wrote {args.out}; review it, then: humotion retarget CLIP --robot {args.mjcf} --config {args.out} --out DIR")
            for line in text.splitlines():
                if line.startswith(f"# {WARNING}"):
                    print(line[2:])
            config = args.out
        elif not args.verify:
            print(text, end="")
        else:
            config = _parsed(text)
    if not args.verify:
        return 0
    return _verify(args.mjcf, config)


def _parsed(text: str):
    """A proposal's RobotConfig, read from its text (nothing written)."""
    from humotion.retarget.robot_config import parse_robot_config
    from humotion.yamlfile import parse_yaml

    return parse_robot_config(parse_yaml(text))


def _verify(mjcf, config) -> int:
    from humotion.retarget.robots import load_robot
    from humotion.retarget.verify import CLIPS, format_table, verify_robot

    robot = load_robot(mjcf, config)
    print(f"verifying {robot.name} on {', '.join(CLIPS)} (retarget + physics check each) ...", flush=True)
    rows = verify_robot(robot)
    print(format_table(rows))
    failed = [r.clip for r in rows if not r.passed]
    limited = [r.clip for r in rows if r.passed and r.limits]
    print(f"verify: {len(rows) - len(failed)} of {len(rows)} clips pass" + (f"; failing: {', '.join(failed)}" if failed else "")
          + (f"; limited by the robot's own motors or ranges (no config change helps): {', '.join(limited)}"
             if limited else ""))
    return 1 if failed else 0
