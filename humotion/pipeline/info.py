"""``humotion info``: what this installation has, for a new user and for bug reports.

Package versions; the action labels the bundled model knows (what a keyframe file's
``action:`` and ``--action`` accept); the robots, with their DoF and MJCF; the bundled keyframe
files; the shared data folder. Each part is gathered by its own function, so a part that cannot
be read (a robot whose MJCF lives in an absent ../shared) says why instead of failing the rest.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

DISTRIBUTIONS = ("numpy", "torch", "mujoco", "mink", "dynamixel-sdk", "tqdm")


def register(sub) -> None:
    p = sub.add_parser(
        "info",
        help="versions, the model's action labels, robots, bundled keyframes, shared data",
        description="Print what this installation has: package versions, the action labels of the bundled\n"
        "model (for a keyframe file's `action:` and --action), the bundled robots (DoF, MJCF), the\n"
        "bundled keyframe files (by name: humotion plan wave), and whether ../shared data is present.\n\n"
        "example: humotion info",
    )
    p.set_defaults(func=run_info)


def versions() -> list[tuple[str, str]]:
    """(distribution, version or "not installed") for each of :data:`DISTRIBUTIONS`."""
    out = []
    for dist in DISTRIBUTIONS:
        try:
            out.append((dist, importlib.metadata.version(dist)))
        except importlib.metadata.PackageNotFoundError:
            out.append((dist, "not installed"))
    return out


def model_actions() -> tuple[Path, list[str] | None, str | None]:
    """(checkpoint, its action labels or None, why not) of the bundled model."""
    from humotion.errors import HumotionError
    from humotion.model import checkpoint
    from humotion.model.sampling import BUNDLED

    try:
        return BUNDLED, list(checkpoint.load(BUNDLED)["actions"]), None
    except (HumotionError, KeyError) as e:
        return BUNDLED, None, str(e)


def robots() -> list[tuple[str, int | None, str]]:
    """(name, DoF or None, MJCF path or why it cannot be loaded) of each bundled robot."""
    import mujoco

    from humotion.errors import HumotionError
    from humotion.retarget.robots import KNOWN_ROBOTS, load_robot

    rows = []
    for name in KNOWN_ROBOTS:
        try:
            robot = load_robot(name)
        except HumotionError as e:
            rows.append((name, None, f"not available: {e}"))
            continue
        hinges = int((robot.model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE).sum())
        rows.append((name, hinges, str(robot.mjcf)))
    return rows


def run_info(args) -> int:
    from humotion import __version__
    from humotion.motion.datasets import shared_root
    from humotion.pipeline.bundled import KEYFRAMES_DIR, bundled_keyframes

    print(f"humotion {__version__}")
    for dist, version in versions():
        print(f"  {dist:14s} {version}")
    ckpt, actions, why = model_actions()
    if actions is None:
        print(f"model: {why}")
    else:
        print(f"model: {ckpt}")
        print(f"actions ({len(actions)}, for `action:` in a keyframe file and --action): {', '.join(actions)}")
    print("robots (--robot NAME; or an MJCF with --config):")
    for name, dof, where in robots():
        print(f"  {name:8s} {'-' if dof is None else dof:>3} DoF  {where}")
    names = bundled_keyframes()
    print(f"bundled keyframes ({KEYFRAMES_DIR}): {', '.join(names) or 'none'}")
    root = shared_root()
    print(f"shared data: {root if root else 'absent (tests that need it are skipped)'}")
    return 0
