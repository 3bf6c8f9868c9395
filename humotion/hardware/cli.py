"""``humotion stream``: send a robot motion to Dynamixel servos, a virtual bus, or nowhere (dry run)."""

from __future__ import annotations

import argparse
import sys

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

examples:
  humotion stream wave-plan/plan.npz --dry-run                   # opens no port, prints the packets
  humotion stream wave-plan/plan.npz --virtual --report r.json   # against the emulated servo chain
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
    p.add_argument("--servo-map", metavar="YAML", default=None, help="servo map (default: the bundled humo20 map)")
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
    from humotion.hardware.servo_map import load_servo_map
    from humotion.hardware.stream import load_stream_input, stream_motion
    from humotion.pipeline.plan_file import plan_verdict
    from humotion.progress import wanted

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
