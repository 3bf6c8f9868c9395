"""Teach-in: pose the robot by hand, store a robot-pose keyframe at each Enter.

The link's torque is turned off so a person can move the limbs; each time they press Enter
the present positions are read (in radians, through the servo map) and stored as a
``robot_pose`` key. The keyframe file is rewritten atomically after every key, so an
interruption keeps the keys taken so far. ``humotion plan`` then makes a natural,
balance-checked motion through those poses.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from humotion.errors import InputError

DEFAULT_SPACING_S = 1.5


def keyframes_document(poses: list[dict[str, float]], robot: str, spacing_s: float = DEFAULT_SPACING_S,
                       action: str | None = None) -> dict:
    """A keyframe document with one robot-pose key per pose, ``spacing_s`` seconds apart."""
    if not poses:
        raise InputError("no poses were recorded")
    doc = {"name": "teach-in", "duration": round(spacing_s * max(1, len(poses) - 1), 6), "fps": 25}
    if action:
        doc["action"] = action
    doc["keys"] = [
        {"time": round(i * spacing_s, 6), "robot_pose": {"robot": robot, "angles": {k: round(float(v), 5) for k, v in p.items()}}}
        for i, p in enumerate(poses)
    ]
    return doc


def record_keys(link, robot: str, out, *, next_key: Callable[[int], bool], spacing_s: float = DEFAULT_SPACING_S,
                action: str | None = None, say: Callable[[str], None] = print) -> list[dict[str, float]]:
    """Record poses from ``link`` until ``next_key`` returns False.

    Args:
        link: an opened-able hardware link (``humotion.hardware.link.ServoLink``).
        robot: robot name written into each key.
        out: keyframe YAML path, rewritten after every key.
        next_key: called before each key with the number of keys so far; True = read a pose
            now (the CLI waits for Enter), False = finish.
        spacing_s: seconds between consecutive keys in the written file.
    Returns:
        The recorded poses, {joint: radians} each.
    """
    import yaml

    from humotion.fileio import write_text

    poses: list[dict[str, float]] = []
    with link:
        link.identify()
        link.configure()
        link.torque_off()
        say("torque is off: pose the robot by hand")
        while next_key(len(poses)):
            pose = link.read_present_radians()
            poses.append(pose)
            write_text(out, yaml.safe_dump(keyframes_document(poses, robot, spacing_s, action), sort_keys=False))
            say(f"key {len(poses)} stored ({len(pose)} joints) -> {out}")
    if not poses:
        raise InputError("no key was recorded (press Enter to store a pose)")
    return poses


def enter_pressed(prompt: str = "Enter: store this pose, q + Enter: finish > ") -> Callable[[int], bool]:
    """A ``next_key`` for the terminal: Enter stores, ``q`` (or end of input) finishes."""
    def ask(n: int) -> bool:
        try:
            return input(prompt).strip().lower() not in ("q", "quit", "done")
        except EOFError:
            return False
    return ask


def register(sub) -> None:
    p = sub.add_parser(
        "record-keys",
        help="teach-in: pose the robot by hand, store a keyframe at each Enter",
        description="Turns torque off, lets you pose the robot by hand, and stores a robot-pose key each time "
        "you press Enter (q + Enter finishes). Then `humotion plan KEYS.yaml` makes a natural, balance-checked "
        "motion through those poses.\n\n"
        "examples:\n"
        "  humotion record-keys --port /dev/ttyUSB0 --robot humo20 --out my_keys.yaml\n"
        "  humotion record-keys --virtual --robot humo20 --out my_keys.yaml   # on the virtual servo bus",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--port", help="serial device of the servo bus, e.g. /dev/ttyUSB0")
    src.add_argument("--virtual", action="store_true", help="use a virtual Protocol 2.0 servo bus on a pty")
    p.add_argument("--baud", type=int, default=None, help="bit/s (default: the servo map's)")
    p.add_argument("--robot", default="humo20", help="robot name written into the keys")
    p.add_argument("--servo-map", default=None, help="servo map YAML (default: the robot's bundled one)")
    p.add_argument("--spacing", type=float, default=DEFAULT_SPACING_S, help="seconds between keys in the file")
    p.add_argument("--action", default=None, help="action label to write into the file")
    p.add_argument("--out", required=True, help="keyframe YAML to write")
    p.set_defaults(func=run_record_keys)


def run_record_keys(args) -> int:
    from humotion.hardware.link import ServoLink
    from humotion.hardware.servo_map import default_servo_map_path, load_servo_map
    from humotion.hardware.stream import open_link

    if args.spacing <= 0:
        raise InputError("--spacing must be positive", field="--spacing")
    servo_map = load_servo_map(args.servo_map or default_servo_map_path(args.robot))
    out = Path(args.out)
    if args.virtual:
        link, cleanup = open_link("virtual", servo_map)  # the virtual chain in its own process
        try:
            poses = record_keys(link, args.robot, out, next_key=enter_pressed(), spacing_s=args.spacing, action=args.action)
        finally:
            cleanup()
    else:
        link = ServoLink(servo_map, args.port, baudrate=args.baud)
        poses = record_keys(link, args.robot, out, next_key=enter_pressed(), spacing_s=args.spacing, action=args.action)
    print(f"wrote {len(poses)} keys to {out.resolve()}; next: humotion plan {out} --robot {args.robot} --out plan")
    return 0
