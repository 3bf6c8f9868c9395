"""``humotion stream``: send a robot motion to Dynamixel servos, a virtual bus, or nowhere (dry run)."""

from __future__ import annotations

import argparse
import sys

from humotion.hardware.servo_map import default_servo_map_path, load_servo_map

DESCRIPTION = """\
Stream a RobotMotion .npz (or the robot motion of a plan.npz) to the robot's servos over
Dynamixel Protocol 2.0.

Pings and identifies every servo in the servo map, sets position mode, turns torque on, moves
slowly to the first frame, streams at the control rate (SYNC_WRITE goals + SYNC_READ present
positions each cycle), and at the end, on Ctrl-C or on any fault turns torque off or holds.
A communication fault (timeout, CRC error, missing servo, hardware error) stops in the cycle
it is found (no further goal; the next bus action is the stop) and exits with code 3.

  humotion stream walk.npz --dry-run                 # opens no port, prints the packets
  humotion stream walk.npz --virtual --report r.json # against the emulated servo chain
  humotion stream walk.npz --port /dev/ttyUSB0 --baud 2000000
"""


def register(subparsers) -> None:
    from humotion.pipeline.cli import _Formatter

    p = subparsers.add_parser("stream", help="stream a robot motion to Dynamixel servos",
                              description=DESCRIPTION, formatter_class=_Formatter)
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
    p.add_argument("--servo-map", metavar="YAML", default=str(default_servo_map_path()), help="servo map")
    p.add_argument("--mjcf", metavar="XML", help="also clamp goals to this MJCF's joint ranges")
    p.add_argument("--on-end", choices=("torque_off", "hold"), default=None,
                   help="at the end, on Ctrl-C and on a fault (default: the map's)")
    p.add_argument("--max-speed", type=float, default=None, metavar="RAD_S",
                   help="global cap on commanded joint speed, on top of the map's")
    p.add_argument("--realtime", action="store_true",
                   help="run the control loop under SCHED_FIFO (root or CAP_SYS_NICE); steadier timing under load")
    p.add_argument("--verbose", action="store_true", help="dry run: print every packet")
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


def run(args) -> int:
    from humotion.hardware.stream import load_stream_input, stream_motion

    from humotion.errors import InputError
    from humotion.pipeline.plan_file import plan_verdict

    motion = load_stream_input(args.file)
    if plan_verdict(args.file) is False:
        if args.port and not args.force:
            raise InputError("this plan failed its physics check: it may topple the robot or overload a servo; "
                             "see its report.html, or pass --force to stream it anyway", path=args.file)
        print(f"warning: {args.file} failed its physics check", file=sys.stderr)
    servo_map = load_servo_map(args.servo_map, mjcf=args.mjcf)
    target = "dry-run" if args.dry_run else "virtual" if args.virtual else args.port
    try:
        report = stream_motion(motion, target, servo_map=servo_map, rate_hz=args.rate, on_end=args.on_end,
                               max_speed=args.max_speed, baudrate=args.baud, log_path=args.log,
                               realtime=args.realtime, verbose=args.verbose)
    except (Exception, KeyboardInterrupt) as e:
        report = getattr(e, "report", None)
        if report is not None:
            _finish(report, args)
        raise
    _finish(report, args)
    return 0


def _finish(report, args) -> None:
    if args.report:
        report.save(args.report)
    print(
        f"stream {report.target}: {report.cycles} cycles ({report.motion_cycles} of motion) at "
        f"{report.achieved_rate_hz:.1f} Hz of {report.rate_hz:g}, period jitter p99 {report.period_jitter_p99_ms:.2f} ms, "
        f"max tracking error {report.max_tracking_error_rad:.4f} rad ({report.max_tracking_error_joint or '-'}), "
        f"goals out of limits {report.goals_out_of_limits}, stopped: {report.stopped_reason}; {report.end_action}",
        file=sys.stdout if report.stopped_reason == "completed" else sys.stderr,
    )
