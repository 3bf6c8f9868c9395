"""``humotion check`` and ``humotion play``.

    humotion check ROBOT_MOTION.npz --robot humo20 [--config YAML] --out DIR [--repair] [--no-dynamic]
        DIR/validation.json + support.png, margin.png, torque.png; exit 1 when it fails
        (with --repair: also DIR/repaired.npz, repair.json; exit 0 when the repair passes).
    humotion play FILE.npz [--robot humo20] [--config YAML] [--out VIDEO.mp4] [--side-by-side] [--human MOTION]
        the MuJoCo viewer where a display exists, else (or with --out) an MP4, with a progress
        bar on a terminal.

``--robot`` names a bundled robot or an MJCF; ``--config`` gives the retarget config of an MJCF
(default: the bundled one of a name, else ``retarget.yaml`` beside the MJCF). MuJoCo is
imported inside the run functions only.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from humotion.errors import InputError


def _load_motion(path):
    """A RobotMotion from a robot-motion .npz or a pipeline plan.npz."""
    path = Path(path)
    if path.suffix.lower() != ".npz":
        raise InputError("expected a robot motion .npz (from `humotion retarget` or a plan)", path=path)
    try:
        from humotion.pipeline.plan_file import load_robot_motion
    except ImportError:
        from humotion.motion.robot_motion import RobotMotion

        return RobotMotion.load(path)
    return load_robot_motion(path)


def _robot(args, motion):
    """What to check or play ``motion`` on: ``--robot`` (else the robot the motion names) as given;
    with ``--config``, the Robot loaded with that config (on ``--robot``, else on the config's
    own MJCF: a motion made for a robot nobody bundled names it only by the config's name)."""
    if args.config is not None:
        from humotion.retarget.robots import load_config_robot, load_robot

        return load_robot(args.robot, config=args.config) if args.robot else load_config_robot(args.config)
    robot = args.robot or motion.robot or motion.meta.get("mjcf")
    if not robot:
        raise InputError("the motion names no robot; pass --robot NAME_OR_MJCF", field="--robot")
    return robot  # build_sim_robot finds the bundled config, or retarget.yaml beside the MJCF


def _settings(args):
    from humotion.sim.settings import load_settings

    return load_settings(args.settings) if getattr(args, "settings", None) else None


def run_check(args) -> int:
    from humotion.fileio import prepare_out_dir, write_json
    from humotion.sim.check import check
    from humotion.sim.settings import default_settings
    from humotion.sim.plots import plot_all
    from humotion.sim.scene import build_sim_robot

    from humotion.retarget.metrics import format_metric
    from humotion.sim.fidelity import PASSED, measure_fidelity, plan_keys, verdict

    motion = _load_motion(args.robot_motion)
    settings = _settings(args)
    robot = _robot(args, motion)
    sim = build_sim_robot(robot, settings)
    v = check(motion, sim, settings, dynamic=not args.no_dynamic)
    out = Path(args.out)
    prepare_out_dir(args.out)
    keys = plan_keys(args.robot_motion)
    fid = None
    if keys is not None:
        from humotion.retarget.robots import load_robot

        human, key_mask, key_qpos, asked, recorded = keys
        fid = measure_fidelity(load_robot(robot) if isinstance(robot, str) else robot, motion, human, key_mask, key_qpos, asked,
                               (settings or default_settings()).fidelity, judge_final=not recorded)
    result = v.to_dict()
    result["fidelity"] = fid.to_dict() if fid is not None else {"faithful": None, "reason": "no keys in this file (a robot motion, not a plan)"}
    result["verdict"] = verdict(v.passed, fid)
    write_json(out / "validation.json", result)
    plot_all(v, out)
    print(f"{result['verdict'].upper()}: safe {'yes' if v.passed else 'NO'} (min CoM margin {v.min_margin_m * 1000:.1f} mm, "
          f"min ZMP margin {v.min_zmp_margin_m * 1000:.1f} mm, max torque {format_metric(result, 'max_torque_ratio', '.2f', 'x limit')}, "
          f"fell at {'-' if v.fell_at_s is None else f'{v.fell_at_s:.2f}s'}); faithful "
          + ("not judged: " + result["fidelity"]["reason"] if fid is None else ("yes" if fid.faithful else "NO")
             + f" (worst key limb direction {'-' if fid.worst_direction_deg is None else f'{fid.worst_direction_deg:.1f}'} deg, "
               f"stretch {fid.stretch:.2f}x)"))
    for r in v.reasons + (fid.reasons if fid is not None else []):
        print(f"  - {r}")
    ok = result["verdict"] == PASSED
    if not v.passed and args.repair:
        from humotion.sim.repair import repair

        from humotion.progress import wanted

        r = repair(motion, sim, settings, before=v, progress=wanted())
        write_json(out / "repair.json", r.to_dict())
        r.motion.save(out / "repaired.npz")
        plot_all(r.after, out / "repaired")
        print(r.summary())
        ok = r.repaired
    print(f"wrote {out / 'validation.json'}")
    return 0 if ok else 1


def run_play(args) -> int:
    from humotion.fileio import check_writable_file
    from humotion.progress import wanted
    from humotion.sim.render import render_motion, view

    motion = _load_motion(args.file)
    robot = _robot(args, motion)
    human = None
    if args.human:
        from humotion.motion.io import load_motion

        human = load_motion(args.human)
    if args.out is None and os.environ.get("DISPLAY") and not args.side_by_side:
        view(motion, robot, loop=args.loop)
        return 0
    out = Path(args.out or Path(args.file).with_suffix(".mp4"))
    check_writable_file(out, field="--out")
    render_motion(motion, robot, out, human=human, side_by_side=args.side_by_side,
                  width=args.width, height=args.height, human_mode="overlay" if args.overlay else "beside",
                  settings=_settings(args), progress=wanted(args.quiet))
    print(f"wrote {out}")
    return 0


CONFIG_HELP = ("robot retarget config YAML (default: the bundled one of a robot name, else retarget.yaml "
               "beside the MJCF)")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "check", help="physics check of a robot motion (and, for a plan, its fidelity to the keys)",
        description="Validate a robot motion in MuJoCo: balance, torques, speeds, collisions, a fall test;\n"
                    "for a plan.npz also whether it does what its keys ask (every key, the last pose, the\n"
                    "time stretch). Writes DIR/validation.json (with 'verdict': passed / unsafe / unfaithful)\n"
                    "and PNG plots; exit code 1 unless passed.\n\n"
                    "examples:\n"
                    "  humotion check wave-plan/plan.npz --robot humo20 --out check/\n"
                    "  humotion check wave-plan/plan.npz --out check-repair/ --repair\n"
                    "  humotion check out/mine/robot_motion.npz --robot my_robot.xml --config my_robot.yaml --out check-mine/")
    p.add_argument("robot_motion", help="robot motion .npz")
    p.add_argument("--robot", help="robot name (humo20) or MJCF path (default: the one the motion names)")
    p.add_argument("--config", help=CONFIG_HELP)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--repair", action="store_true", help="try to repair a failing motion (repaired.npz, repair.json)")
    p.add_argument("--no-dynamic", action="store_true", help="skip the physics playback")
    p.add_argument("--settings", help="thresholds YAML (default: humotion/sim/defaults.yaml)")
    p.set_defaults(func=run_check)

    p = subparsers.add_parser(
        "play", help="play a robot motion: MuJoCo viewer, or an MP4 when headless",
        description="Open the MuJoCo viewer where a display exists; otherwise (or with --out) render an MP4,\n"
                    "with a progress bar on a terminal.\n\n"
                    "examples:\n"
                    "  humotion play wave-plan/plan.npz --out wave.mp4\n"
                    "  humotion play wave-plan/plan.npz --side-by-side --out wave-physics.mp4")
    p.add_argument("file", help="robot motion .npz")
    p.add_argument("--robot", help="robot name or MJCF path (default: the one the motion names)")
    p.add_argument("--config", help=CONFIG_HELP)
    p.add_argument("--out", help="MP4 to write (default: FILE with .mp4 when headless)")
    p.add_argument("--side-by-side", action="store_true", help="plan beside its physics playback")
    p.add_argument("--human", help="human motion file (BVH ...) to draw as a skeleton")
    p.add_argument("--overlay", action="store_true", help="draw the skeleton on the robot instead of beside it")
    p.add_argument("--width", type=int, default=640,
                   help="panel width in pixels, a multiple of 8 (default: 640, as in report.html)")
    p.add_argument("--height", type=int, default=480,
                   help="panel height in pixels, a multiple of 8 (default: 480, as in report.html)")
    p.add_argument("--loop", action="store_true", help="viewer: loop until closed")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--settings", help="thresholds YAML for the physics playback")
    p.set_defaults(func=run_play)


if __name__ == "__main__":  # pragma: no cover
    from humotion.pipeline.cli import main

    sys.exit(main(sys.argv[1:]))
