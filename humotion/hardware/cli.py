"""``humotion stream``: send a robot motion to Dynamixel servos, a virtual bus, or nowhere (dry run)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

DESCRIPTION = """\
Stream a RobotMotion .npz (or the robot motion of a plan.npz) to the robot's servos over
Dynamixel Protocol 2.0.

Pings and identifies every servo in the servo map, sets position mode, turns torque on, moves
slowly to the first frame, streams at the control rate (SYNC_WRITE goals + SYNC_READ present
positions each cycle), and at the end, on Ctrl-C / SIGTERM / SIGHUP or on any fault holds the
last pose (default) or turns torque off (--on-end torque_off).
A communication fault (timeout, CRC error, missing servo, hardware error) stops in the cycle
it is found (no further goal; the next bus action is the stop) and exits with code 3.
Exit codes: 0 done, 2 bad input, 3 hardware fault, 4 degraded (below 95 % of the rate or
more than 1 % of the motion's cycles skipped; --accept-degraded makes it 0), 128 + the
signal's number when stopped by one (130 SIGINT, 143 SIGTERM, 129 SIGHUP).
A progress bar of the cycles is shown on stderr when it is a terminal (--quiet: none).

With --config (a robot's retarget config, as given to retarget, check and plan) the joint
limits are that config's robot model's ranges, the ones the plan was retargeted and checked
in: the servo map (default: servo_map.yaml beside the config) must give exactly those, and a
plan made for another robot, or with other joints, is refused (exit 2). A robot with no servo
map yet: --dry-run streams with a provisional one (IDs 1..N in the model's joint order) and
prints it to start from.

examples:
  humotion stream wave-plan/plan.npz --dry-run                   # opens no port, prints the packets
  humotion stream wave-plan/plan.npz --virtual --report r.json   # against the emulated servo chain
  humotion stream wave-plan/plan.npz --config humotion/assets/robots/humo20/retarget.yaml --virtual
  humotion stream plan/plan.npz --config my_robot.yaml --dry-run   # my_robot has no servo map yet: a provisional one
  humotion stream out/walk/robot_motion.npz --port /dev/ttyUSB0 --baud 2000000
"""


def register(subparsers) -> None:
    p = subparsers.add_parser("stream", help="stream a robot motion to Dynamixel servos", description=DESCRIPTION)
    p.add_argument("file", metavar="FILE", help="RobotMotion .npz (RobotMotion.save) or a plan.npz")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", metavar="DEV", help="serial device of the servo bus, e.g. /dev/ttyUSB0")
    where.add_argument("--virtual", action="store_true", help="stream to a virtual Protocol 2.0 servo chain (pty)")
    where.add_argument("--dry-run", action="store_true", help="open no port; print what would be sent")
    p.add_argument("--baud", type=int, default=None, metavar="B", help="bit/s (default: the servo map's)")
    p.add_argument("--rate", type=_rate, default=None, metavar="HZ",
                   help="control rate in Hz, or 'motion' for the motion's fps (default: the map's, 125)")
    p.add_argument("--report", metavar="JSON", help="write the stream report here")
    p.add_argument("--log", metavar="CSV|NPZ", help="write the per-cycle goal/present log here")
    p.add_argument("--config", metavar="YAML", default=None,
                   help="robot retarget config: stream within its robot model's joint ranges (the plan must be "
                        "for its robot; the servo map must agree with them)")
    p.add_argument("--servo-map", metavar="YAML", default=None,
                   help="servo map (default: servo_map.yaml beside --config, else the bundled humo20 map)")
    p.add_argument("--mjcf", metavar="XML", help="also clamp goals to this MJCF's joint ranges")
    p.add_argument("--on-end", choices=("hold", "torque_off"), default=None,
                   help="at the end, on a stop signal and on a fault: hold the last pose or go limp "
                        "(default: the map's; humo20: hold)")
    p.add_argument("--max-speed", type=float, default=None, metavar="RAD_S",
                   help="global cap on commanded joint speed, on top of the map's")
    p.add_argument("--realtime", action="store_true",
                   help="run the control loop under SCHED_FIFO (root or CAP_SYS_NICE); steadier timing under load")
    p.add_argument("--verbose", action="store_true", help="dry run: print every packet")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--accept-degraded", action="store_true",
                   help="exit 0 for a run that reached its end below 95 %% of the rate or skipping cycles "
                        "(it is still reported degraded)")
    p.add_argument("--force", action="store_true",
                   help="stream a plan that failed its physics check to a real port (refused otherwise)")
    p.set_defaults(func=run)


def _rate(text: str):
    if text == "motion":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a rate in Hz nor 'motion': {text!r}") from None


EXIT_DEGRADED = 4


def run(args) -> int:
    import signal

    from humotion.errors import InputError
    from humotion.hardware.stream import load_stream_input, stream_motion
    from humotion.pipeline.plan_file import plan_verdict
    from humotion.progress import wanted

    motion = load_stream_input(args.file)
    if plan_verdict(args.file) is False:
        if args.port and not args.force:
            raise InputError("this plan failed its physics check: it may topple the robot or overload a servo; "
                             "see its report.html, or pass --force to stream it anyway", path=args.file)
        print(f"warning: {args.file} failed its physics check", file=sys.stderr)
    servo_map = _servo_map(args, motion)
    target = "dry-run" if args.dry_run else "virtual" if args.virtual else args.port
    try:
        report = stream_motion(motion, target, servo_map=servo_map, rate_hz=args.rate, on_end=args.on_end,
                               max_speed=args.max_speed, baudrate=args.baud, log_path=args.log,
                               realtime=args.realtime, verbose=args.verbose, accept_degraded=args.accept_degraded,
                               progress=wanted(args.quiet) and not args.verbose)
    except (Exception, KeyboardInterrupt) as e:
        report = getattr(e, "report", None)
        if report is not None:
            _finish(report, args)
        if isinstance(e, KeyboardInterrupt) and report is not None and report.stop_signal:
            _say(f"humotion stream: interrupted by {report.stop_signal}", sys.stderr)
            return 128 + int(getattr(signal, report.stop_signal))
        raise
    _finish(report, args)
    if report.stopped_reason == "degraded" and not report.degraded_accepted:
        _say(f"humotion stream: degraded: {report.degraded_reason} (--accept-degraded to accept)", sys.stderr)
        return EXIT_DEGRADED
    return 0


def _servo_map(args, motion):
    """The servo map to stream ``motion`` with: ``--servo-map`` (default the bundled humo20
    map) checked against the MJCF it names; with ``--config``, checked against that config's
    robot model instead (default ``servo_map.yaml`` beside the config), once the motion is
    known to be for that robot. ``--mjcf`` narrows the limits further."""
    from humotion.hardware.servo_map import (
        RobotRanges,
        load_servo_map,
        servo_map_beside,
    )
    from humotion.retarget.robots import load_config_robot

    if args.config is None:
        return load_servo_map(args.servo_map, mjcf=args.mjcf)
    robot = load_config_robot(args.config)
    _check_motion_is_for(robot, motion, args.file)
    ranges = RobotRanges.of_robot(robot)
    path = Path(args.servo_map) if args.servo_map else servo_map_beside(args.config)
    if args.servo_map is None and not path.exists():
        smap = _provisional_map(robot.name, ranges, path, dry_run=args.dry_run)
    else:
        smap = load_servo_map(path, robot=ranges)
        if smap.robot != robot.name:
            _say(f"warning: the servo map {path} is for robot `{smap.robot}`, the config for `{robot.name}` "
                 "(their joint ranges agree)", sys.stderr)
    return smap.clamped_to_mjcf(args.mjcf) if args.mjcf else smap


def _check_motion_is_for(robot, motion, path) -> None:
    """InputError unless ``motion`` was made for ``robot``: the same robot (where the motion
    names one) and the same joints."""
    from humotion.errors import InputError

    made_for = motion.robot
    if made_for and made_for != robot.name and not _is_file(made_for, robot.mjcf):
        raise InputError(f"this motion is for robot `{made_for}`, the config ({robot.config.path}) is for "
                         f"`{robot.name}`: stream it with its own robot's config, or plan it on this robot",
                         path=path, field="robot")
    mine, theirs = set(motion.joint_names), set(robot.joint_names)
    if mine != theirs:
        lacks = ", ".join(j for j in robot.joint_names if j not in mine) or "none"
        extra = ", ".join(j for j in motion.joint_names if j not in theirs) or "none"
        raise InputError(f"the motion's joints are not those of `{robot.name}` ({robot.config.path}): it lacks "
                         f"{lacks}; the robot lacks {extra}", path=path, field="joint_names")


def _is_file(text: str, path: Path) -> bool:
    """Whether ``text`` names the file ``path`` (a motion made for an MJCF names its path)."""
    try:
        return Path(text).resolve() == path
    except (OSError, ValueError):  # not a path at all (a NUL byte, a loop of links)
        return False


def _provisional_map(name: str, ranges, path, *, dry_run: bool):
    """A dry run's servo map for a robot that has none (printed, with what to do); any other
    target is refused with the file to write and an example."""
    from humotion.errors import ConfigError
    from humotion.hardware.servo_map import (
        SCHEMA_PATH,
        parse_servo_map,
        provisional_servo_map_text,
    )

    text, left_out = provisional_servo_map_text(name, ranges)
    if not dry_run:
        first = [line for line in text.splitlines() if not line.startswith("#")][:3]
        raise ConfigError(f"no servo map for robot `{name}`: write {path} (or pass --servo-map YAML), one line per "
                          "servo with its Dynamixel ID and the joint's range in the robot model, e.g.\n  "
                          + "\n  ".join(first) + f"\n(fields: {SCHEMA_PATH}); --dry-run streams with a provisional "
                          "map (IDs 1..N in the model's joint order) and prints it", path=path, field="--servo-map")
    skipped = f"; left out (no range a servo can turn through): {', '.join(left_out)}" if left_out else ""
    _say(f"warning: no servo map for robot `{name}` ({path} is absent): dry run with this provisional map, "
         f"IDs 1..N in the model's joint order{skipped}; set the real IDs, directions and offsets and save it "
         f"as {path} before streaming to servos:\n{text}", sys.stderr)
    return parse_servo_map(text, robot=ranges)


def _finish(report, args) -> None:
    if args.report:
        report.save(args.report)  # first: after a SIGHUP the terminal may be gone
    if report.targets_outside_limits:
        _say(f"warning: {report.targets_outside_limits} target values of the motion were outside the servo limits "
             f"and were clamped (worst: {report.targets_outside_worst})", sys.stderr)
    _say(summary_line(report), sys.stdout if report.stopped_reason == "completed" else sys.stderr)


def summary_line(report) -> str:
    """One line for the terminal: cycles, rate, jitter, tracking, clamping, how it stopped."""
    stopped = report.stopped_reason
    if report.stop_signal and stopped == "interrupted":
        stopped += f" by {report.stop_signal}"
    elif stopped == "fault":
        where = report.fault_phase or "before streaming"
        stopped += f" {where}" if report.fault_cycle is None else f" in cycle {report.fault_cycle} ({where})"
    elif stopped == "degraded":
        stopped += f" ({report.degraded_reason}{', accepted' if report.degraded_accepted else ''})"
    return (f"stream {report.target}: {report.cycles} cycles ({report.motion_cycles} of motion) at "
            f"{report.achieved_rate_hz:.1f} Hz of {report.rate_hz:g}, period jitter p99 "
            f"{report.period_jitter_p99_ms:.2f} ms, max tracking error {report.max_tracking_error_rad:.4f} rad "
            f"({report.max_tracking_error_joint or '-'}), goals clamped {report.goals_clamped}, speed-capped "
            f"{report.goals_speed_capped}, stopped: {stopped}; {report.end_action}")


def _say(text: str, stream) -> None:
    """Print, unless the terminal is gone (SIGHUP): the report file already has it."""
    try:
        print(text, file=stream, flush=True)
    except OSError:
        pass
