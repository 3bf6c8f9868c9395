"""``humotion export``: a plan or robot motion in the formats other tools read.

Formats (docs/formats.md):

* ``gmr-pkl``: GMR's motion pickle (``humotion.retarget.export.write_gmr_pkl``), for the
  tracking-policy trainers built on GMR;
* ``csv``: the headerless BeyondMimic / mjlab CSV and its ``<stem>.joints.json`` sidecar
  (``humotion.retarget.export.write_tracking_csv``);
* ``bvh``: the human motion as a rotation-driven rig for Blender and other animation tools
  (``humotion.motion.bvh_rig.write_rig_bvh``).

The robot formats take a ``plan.npz`` or a ``robot_motion.npz``; ``bvh`` takes a ``plan.npz``
(its human motion) or any motion file (BVH, CMU .txt, Motion .npz).
"""

from __future__ import annotations

from pathlib import Path

from humotion.errors import InputError

FORMATS = ("gmr-pkl", "csv", "bvh")


def export(source, fmt: str, out, *, robot=None, config=None) -> list[Path]:
    """Write ``source`` in format ``fmt`` to ``out``.

    Args:
        source: a plan.npz or robot_motion.npz path (any format), or a motion file (bvh only).
        fmt: one of ``FORMATS``.
        out: the file to write (the csv's sidecar goes beside it).
        robot: for ``gmr-pkl``, the robot name or MJCF (default: the one the motion names).
        config: its retarget config YAML, for an MJCF without a bundled one.
    Returns:
        the paths written.
    Raises:
        InputError: unknown format, unreadable source, or ``out`` is a folder.
    """
    if fmt not in FORMATS:
        raise InputError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}", field="--format")
    source, out = Path(source), Path(out)
    if not source.exists():
        raise InputError("no such file", path=source)
    if out.is_dir():
        raise InputError("--out names a folder; give the file to write", path=out, field="--out")
    if fmt == "bvh":
        from humotion.motion.bvh_rig import write_rig_bvh

        return [write_rig_bvh(human_motion(source), out)]
    motion = _robot_motion(source)
    if fmt == "csv":
        from humotion.retarget.export import write_tracking_csv

        return list(write_tracking_csv(motion, out))
    from humotion.retarget.export import write_gmr_pkl
    from humotion.retarget.robots import load_robot

    name = robot or motion.robot
    if not name:
        raise InputError("the robot motion names no robot; pass --robot", path=source, field="--robot")
    return [write_gmr_pkl(motion, load_robot(name, config=config), out)]


def _robot_motion(source: Path):
    from humotion.pipeline.plan_file import load_robot_motion

    if source.suffix.lower() != ".npz":
        raise InputError("gmr-pkl and csv export a plan.npz or robot_motion.npz", path=source)
    return load_robot_motion(source)


def human_motion(source: Path):
    """The human Motion of a plan.npz, or of any motion file :func:`humotion.load_motion` reads."""
    from humotion.motion.cli import npz_kind
    from humotion.motion.io import load_motion
    from humotion.pipeline.plan_file import Plan

    kind = npz_kind(source) if source.suffix.lower() == ".npz" else None
    if kind == "plan":
        return Plan.load(source).human
    if kind == "robot_motion":
        raise InputError("a robot_motion.npz holds no human motion: export bvh from a plan.npz or a motion file",
                         path=source)
    return load_motion(source)


def register(sub) -> None:
    p = sub.add_parser(
        "export",
        help="write a plan or robot motion for other tools: GMR pickle, BeyondMimic/mjlab CSV, rig BVH",
        description="Export a plan.npz or robot_motion.npz in a format other tools read (docs/formats.md):\n"
        "  gmr-pkl  GMR's motion pickle (fps, root_pos, root_rot xyzw, dof_pos, local_body_pos, link_body_list)\n"
        "  csv      headerless BeyondMimic / mjlab CSV (root pos, root quat xyzw, joints in MJCF order)\n"
        "           and its <stem>.joints.json sidecar (fps, joint names)\n"
        "  bvh      the human motion as a rotation-driven rig for Blender (also from any motion file)\n\n"
        "examples:\n"
        "  humotion export wave-plan/plan.npz --format gmr-pkl --out wave.pkl\n"
        "  humotion export out/walk/robot_motion.npz --format csv --out walk.csv\n"
        "  humotion export wave-plan/plan.npz --format bvh --out wave.bvh",
    )
    p.add_argument("file", help="a plan.npz or robot_motion.npz (bvh: also a .bvh, CMU .txt or Motion .npz)")
    p.add_argument("--format", required=True, choices=FORMATS, help="output format")
    p.add_argument("--out", required=True, help="file to write")
    p.add_argument("--robot", default=None,
                   help="gmr-pkl: robot name or MJCF for the body positions (default: the one the motion names)")
    p.add_argument("--config", default=None, help="gmr-pkl: robot retarget config YAML (default: the bundled one of a "
                   "robot name, else retarget.yaml beside the MJCF)")
    p.set_defaults(func=run_export)


def run_export(args) -> int:
    for path in export(args.file, args.format, args.out, robot=args.robot, config=args.config):
        print(f"wrote {path}")
    return 0
