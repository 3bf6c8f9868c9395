"""Data-layer command: ``humotion inspect``.

``inspect`` reads every file humotion writes: motion files (BVH, the rig BVH of ``humotion
export``, CMU .txt, Motion .npz), ``plan.npz`` and ``robot_motion.npz`` (told apart by their
keys, so this layer needs nothing from the pipeline), GMR pickles and both CSV layouts.
numpy and the readers are imported when a file is read, so building the CLI parser stays light;
a .pkl or .csv is read without mujoco or mink.
"""

from __future__ import annotations

from pathlib import Path

from humotion.errors import InputError


def register(sub) -> None:
    p = sub.add_parser(
        "inspect",
        help="read any file humotion reads or writes and summarise it",
        description="Read a motion file (BVH, CMU .txt, Motion .npz), a plan.npz, a robot_motion.npz or an export "
        "(GMR .pkl, CSV) and print frames, rate, duration, joints and ranges.\n\n"
        "examples:\n"
        "  humotion inspect walk.bvh --unit-scale 0.01\n"
        "  humotion inspect wave-plan/plan.npz\n"
        "  humotion inspect wave.pkl",
    )
    p.add_argument("file", help="a .bvh, CMU .txt, Motion/plan/robot_motion .npz, GMR .pkl or robot-motion .csv")
    p.add_argument("--unit-scale", type=float, default=None,
                   help="BVH: metres per file unit (default: from the figure's height: <3 m, <300 cm, else mm)")
    p.add_argument("--raw", action="store_true", help="keep the file's own skeleton instead of the canonical one")
    p.set_defaults(func=run_inspect)


def run_inspect(args) -> int:
    path = Path(args.file)
    if not path.exists():
        raise InputError("no such file", path=path)
    suffix = path.suffix.lower()
    kind = npz_kind(path) if suffix == ".npz" else None
    print(f"{args.file}")
    if kind == "plan":
        _print_plan(path)
    elif kind == "robot_motion":
        from humotion.motion.robot_motion import RobotMotion

        _print_robot(RobotMotion.load(path))
    elif suffix == ".pkl":
        _print_gmr(path)
    elif suffix == ".csv":
        _print_csv(path)
    else:
        from humotion.motion.io import load_motion

        _print_motion(load_motion(path, canonical=not args.raw, unit_scale=args.unit_scale))
    return 0


def npz_kind(path) -> str:
    """What a humotion ``.npz`` holds, from its keys: "plan", "robot_motion" or "motion".

    Raises:
        InputError: not an .npz, or none of humotion's.
    """
    import numpy as np

    try:
        with np.load(path, allow_pickle=False) as z:
            if "schema" in z.files and str(z["schema"]) == _PLAN_SCHEMA:
                return "plan"
            if "qpos" in z.files:
                return "robot_motion"
            if "positions" in z.files:
                return "motion"
            keys = ", ".join(z.files[:8])
    except (OSError, ValueError) as e:
        raise InputError(f"not an .npz file ({e})", path=path) from None
    raise InputError(f"not a humotion .npz (a plan, robot motion or Motion); its keys: {keys}", path=path)


_PLAN_SCHEMA = "humotion.plan"  # humotion.pipeline.plan_file.SCHEMA: the pipeline sits above this layer


def _print_motion(m, indent: str = "  ") -> None:
    import numpy as np

    z = m.positions[..., 2][m.mask]
    print(f"{indent}frames {m.num_frames} at {m.fps:g} fps = {m.duration:.2f} s, action {m.action or '-'}")
    print(f"{indent}joints {m.skeleton.num_joints}: {', '.join(m.skeleton.names)}")
    missing = [n for n, k in zip(m.skeleton.names, m.mask.any(axis=0)) if not k]
    print(f"{indent}missing joints: {', '.join(missing) or 'none'}")
    print(f"{indent}height range z {np.min(z):.3f} .. {np.max(z):.3f} m")


def _print_robot(rm, indent: str = "  ", fps_known: bool = True) -> None:
    import numpy as np

    rate = f"{rm.fps:g} fps = {rm.duration:.2f} s" if fps_known else "(fps not stored in this file)"
    print(f"{indent}robot {rm.robot or '-'}: frames {rm.num_frames} at {rate}")
    print(f"{indent}joints {len(rm.joint_names)}: {', '.join(rm.joint_names)}")
    if rm.has_free_joint:
        root = rm.qpos[:, :3]
        travel = float(np.linalg.norm(root[-1, :2] - root[0, :2]))
        print(f"{indent}root height z {root[:, 2].min():.3f} .. {root[:, 2].max():.3f} m, travel {travel:.3f} m")
    angles = rm.joint_angles
    if angles.shape[1]:
        widest = int(np.argmax(np.ptp(angles, axis=0)))
        print(f"{indent}joint angles {angles.min():.3f} .. {angles.max():.3f} rad; widest swing "
              f"{rm.joint_names[widest]} {np.ptp(angles[:, widest]):.3f} rad")


def _print_plan(path) -> None:
    import json

    import numpy as np

    from humotion.motion.canonical import CANONICAL
    from humotion.motion.motion import Motion
    from humotion.motion.robot_motion import RobotMotion

    with np.load(path, allow_pickle=False) as z:
        try:
            validation = json.loads(str(z["validation_json"]))
            meta = json.loads(str(z["meta_json"]))
            human = Motion(z["human_positions"], float(z["human_fps"]), CANONICAL,
                           action=str(z["human_action"]) or None, mask=z["human_mask"], source=str(path))
            robot = RobotMotion(z["robot_qpos"], float(z["robot_fps"]), tuple(str(s) for s in z["robot_joint_names"]),
                                robot=str(z["robot_name"]), has_free_joint=bool(z["robot_has_free_joint"]))
            version = int(z["schema_version"])
            fidelity = json.loads(str(z["fidelity_json"])) if "fidelity_json" in z.files else {}
        except KeyError as e:
            raise InputError(f"plan file without its {e.args[0]!r} array", path=path) from None
        except (ValueError, InputError) as e:
            raise InputError(f"malformed plan file ({e})", path=path) from None
    check = "passed" if validation.get("passed") else "failed: " + "; ".join(validation.get("reasons", [])[:3])
    faithful = {True: "yes", False: "no"}.get(fidelity.get("faithful"), "not recorded")
    print(f"  plan (schema {version}): physics check {check}{', repaired' if meta.get('repaired') else ''}; "
          f"faithful to its keys: {faithful}")
    print("  human motion:")
    _print_motion(human, indent="    ")
    print("  robot motion:")
    _print_robot(robot, indent="    ")


def _print_gmr(path) -> None:
    from humotion.retarget.export import gmr_to_robot_motion, read_gmr_pkl

    data = read_gmr_pkl(path)
    bodies = data["link_body_list"] or []
    print(f"  GMR motion pickle: {len(bodies)} bodies ({', '.join(bodies[:6])}{', ...' if len(bodies) > 6 else ''})")
    _print_robot(gmr_to_robot_motion(data))


def _print_csv(path) -> None:
    import numpy as np

    from humotion.motion.robot_motion import RobotMotion

    with open(path, encoding="utf-8", errors="replace") as f:
        first = f.readline()
    if first.startswith("root_x,"):  # humotion retarget's robot_motion.csv: a header, quaternion w x y z, no fps
        names = first.strip().split(",")[7:]
        try:
            motion = RobotMotion(np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2), 1.0, names)
        except ValueError as e:  # InputError is one too
            raise InputError(f"not a robot-motion CSV ({e})", path=path) from None
        print("  robot-motion CSV (header, quaternion wxyz)")
        _print_robot(motion, fps_known=False)
        return
    from humotion.retarget.export import read_tracking_csv

    print("  tracking CSV (BeyondMimic / mjlab: no header, quaternion xyzw) with its .joints.json")
    _print_robot(read_tracking_csv(path))
