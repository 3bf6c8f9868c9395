"""Benchmark: sustained SYNC_WRITE + SYNC_READ streaming to 20 servos at 2 Mbps.

Streams a constructed 20-joint motion with :func:`humotion.hardware.stream.stream_motion`
through the official dynamixel_sdk to the virtual Protocol 2.0 bus, which runs in its own
process (as real servos are not in ours) and delays every reply by its physical wire time.

Figures: achieved rate, p99 / max period jitter, drift (lateness of the last cycle against
the ideal ``t0 + k * period`` schedule, and its fitted slope), bus time per cycle against its
physical minimum (bytes x 10 bits / baud), overruns. Baseline, same process, same bus: the
usual ``sleep(period - elapsed)`` loop, whose sleep overshoots add up.

Targets (issue 5): 125 Hz, p99 jitter <= 1 ms, no drift over 60 s.

    python benchmarks/hardware_stream.py              # 60 s of motion
    python benchmarks/hardware_stream.py --seconds 10 # shorter
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from humotion.hardware.link import ServoLink
from humotion.hardware.servo_map import load_servo_map
from humotion.hardware.stream import sample_targets, stream_motion
from humotion.hardware.timing import period_stats, use_realtime_priority
from humotion.motion.robot_motion import RobotMotion


def constructed_motion(servo_map, seconds: float, fps: float = 30.0) -> RobotMotion:
    """Every joint swings at 0.3-0.7 Hz over a third of its range, starting at 0 rad."""
    t = np.arange(int(seconds * fps) + 1) / fps
    cols = []
    for j, s in enumerate(servo_map.servos):
        lo, hi = s.limits
        amp = min(hi, -lo, (hi - lo) / 3) * 0.9 if lo < 0 < hi else 0.0
        cols.append(amp * np.sin(2 * np.pi * (0.3 + 0.02 * j) * t))
    return RobotMotion(qpos=np.stack(cols, axis=1), fps=fps, joint_names=servo_map.joints,
                       robot="humo20", has_free_joint=False)


class BusProcess:
    """``python -m humotion.hardware.virtual_bus`` in a child process; ``.port`` is its pty."""

    def __init__(self, ids, baud: int):
        spec = ",".join(str(i) for i in ids)
        self.proc = subprocess.Popen([sys.executable, "-m", "humotion.hardware.virtual_bus", "--ids", spec,
                                      "--baud", str(baud)], stdout=subprocess.PIPE, text=True)
        self.port = self.proc.stdout.readline().strip()
        if not self.port:
            raise RuntimeError("virtual bus process did not start")

    def close(self):
        self.proc.terminate()
        self.proc.wait(timeout=5)


def naive_baseline(servo_map, port: str, rate: float, seconds: float) -> dict:
    """The common loop: work, then sleep(period - elapsed). Same link, same bus."""
    link = ServoLink(servo_map, port)
    link.open()
    try:
        link.identify()
        link.configure()
        link.torque_on()
        motion = constructed_motion(servo_map, seconds)
        targets, _ = sample_targets(motion, servo_map, rate)
        period = 1.0 / rate
        starts = []
        t0 = time.monotonic()
        for q in targets:
            start = time.monotonic()
            starts.append(start)
            link.write_goals({s.id: s.to_ticks(float(v)) for s, v in zip(servo_map.servos, q)})
            link.read_present()
            time.sleep(max(0.0, period - (time.monotonic() - start)))
        link.torque_off()
    finally:
        link.close()
    deadlines = t0 + np.arange(len(starts)) * period
    return period_stats(starts, deadlines, period) | {"cycles": len(starts),
                                                     "slope_ms_per_min": _slope(starts, deadlines)}


def _slope(starts, deadlines) -> float:
    """Least-squares slope of lateness (start - deadline) over time, ms per minute."""
    starts, deadlines = np.asarray(starts), np.asarray(deadlines)
    late_ms = (starts - deadlines) * 1e3
    t_min = (starts - starts[0]) / 60.0
    return float(np.polyfit(t_min, late_ms, 1)[0]) if len(starts) > 2 else 0.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="seconds of motion to stream")
    parser.add_argument("--rate", type=float, default=125.0)
    parser.add_argument("--baud", type=int, default=2_000_000)
    parser.add_argument("--baseline-seconds", type=float, default=None,
                        help="seconds for the naive baseline (default: min(seconds, 15))")
    parser.add_argument("--json", help="also write the figures here")
    parser.add_argument("--realtime", action="store_true",
                        help="run the stream and the bus process under SCHED_FIFO (root / CAP_SYS_NICE)")
    args = parser.parse_args(argv)

    servo_map = load_servo_map()
    bus = BusProcess(servo_map.ids, args.baud)
    realtime = args.realtime and use_realtime_priority(pid=bus.proc.pid) and use_realtime_priority()
    try:
        motion = constructed_motion(servo_map, args.seconds)
        link = ServoLink(servo_map, bus.port, baudrate=args.baud)
        t = time.monotonic()
        cpu = time.process_time()
        with tempfile.TemporaryDirectory() as tmp:
            report = stream_motion(motion, link, servo_map=servo_map, rate_hz=args.rate, settle_s=0.1,
                                   log_path=Path(tmp) / "log.npz")
            wall, cpu = time.monotonic() - t, time.process_time() - cpu
            with np.load(Path(tmp) / "log.npz") as log:
                slope = _slope(log["t"], log["deadline"])
        link.close()
        base_s = args.baseline_seconds or min(args.seconds, 15.0)
        base = naive_baseline(servo_map, bus.port, args.rate, base_s)
    finally:
        bus.close()

    period_ms = 1e3 / args.rate
    bus_min = report.bus_physical_min_ms
    print(f"hardware_stream: {len(servo_map.servos)} servos, {args.rate:g} Hz ({period_ms:.1f} ms), "
          f"{args.baud} bit/s, virtual bus in a child process, {os.cpu_count()} CPUs, load "
          f"{os.getloadavg()[0]:.1f}, scheduling {'SCHED_FIFO' if realtime else 'normal'}")
    print(f"  streamed          {report.cycles} cycles ({report.motion_cycles} of motion) in {wall:.1f} s, "
          f"stopped: {report.stopped_reason}")
    print(f"  achieved rate     {report.achieved_rate_hz:.3f} Hz  (target {args.rate:g})")
    print(f"  period jitter     p99 {report.period_jitter_p99_ms:.3f} ms, max {report.period_jitter_max_ms:.3f} ms"
          f"  (target p99 <= 1 ms)")
    print(f"  drift             last cycle {report.drift_ms:+.3f} ms from the ideal schedule after "
          f"{report.duration_s:.1f} s; lateness p99 {report.lateness_p99_ms:.3f} ms")
    print(f"  overruns          {report.overruns} (skipped {report.skipped_cycles})")
    print(f"  bus time / cycle  mean {report.bus_time_mean_ms:.3f} ms, p99 {report.bus_time_p99_ms:.3f} ms; "
          f"physical minimum {bus_min:.3f} ms ({int(round(bus_min * args.baud / 1e4))} bytes x 10 / baud): "
          f"ratio {report.bus_time_mean_ms / bus_min:.2f}x; {100 * report.bus_time_mean_ms / period_ms:.0f}% "
          "of the period")
    print(f"  tracking error    max {report.max_tracking_error_rad:.4f} rad ({report.max_tracking_error_joint}), "
          f"rms {report.rms_tracking_error_rad:.4f} rad; goals out of limits {report.goals_out_of_limits}")
    print(f"  CPU               {cpu / wall * 100:.0f}% of one core for the streaming process")
    print(f"  baseline (sleep(period - elapsed), {base['cycles']} cycles): rate {base['achieved_rate_hz']:.3f} Hz, "
          f"jitter p99 {base['period_jitter_p99_ms']:.3f} ms, drift {base['drift_ms']:+.1f} ms "
          f"({base['slope_ms_per_min']:+.1f} ms/min)")
    print(f"  ratio             drift slope ours {slope:+.3f} ms/min vs baseline {base['slope_ms_per_min']:+.1f} ms/min; "
          f"jitter p99 ours/baseline {report.period_jitter_p99_ms / max(base['period_jitter_p99_ms'], 1e-9):.2f}")
    ok = (report.stopped_reason == "completed" and report.period_jitter_p99_ms <= 1.0
          and abs(report.drift_ms) < period_ms and abs(report.achieved_rate_hz - args.rate) < 0.01 * args.rate)
    print(f"  targets           {'met' if ok else 'NOT met'}")
    if args.json:
        from humotion.fileio import write_json

        write_json(args.json, {"report": report.to_dict(), "baseline": base, "wall_s": wall, "realtime": realtime,
                               "cpu_fraction": cpu / wall, "drift_slope_ms_per_min": slope, "targets_met": ok})
    return 0


if __name__ == "__main__":
    sys.exit(main())
