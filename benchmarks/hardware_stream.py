"""Benchmark: sustained SYNC_WRITE + SYNC_READ streaming to 20 servos at 2 Mbps.

Streams a constructed 20-joint motion with :func:`humotion.hardware.stream.stream_motion`
through the official dynamixel_sdk to the virtual Protocol 2.0 bus, which runs in its own
process (as real servos are not in ours, :class:`~humotion.hardware.virtual_bus.
VirtualBusProcess`, on a private AF_UNIX socket as ``humotion stream --virtual``) and delays every
reply by its physical wire time plus a 1 ms adapter latency.

Figures: achieved rate, p99 / max period jitter, drift (lateness of the last cycle against
the ideal ``t0 + k * period`` schedule, and its fitted slope), bus time per cycle against its
physical minimum (bytes x 10 bits / baud), overruns. Baseline, same process, same bus: the
usual ``sleep(period - elapsed)`` loop, whose sleep overshoots add up.

Targets (issue 5): 125 Hz, p99 jitter <= 1 ms, no drift over 60 s. The 30-minute soak is
``benchmarks/hardware_soak.py``.

    python benchmarks/hardware_stream.py              # 60 s of motion
    python benchmarks/hardware_stream.py --seconds 10 # shorter
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from humotion.hardware.link import ServoLink
from humotion.hardware.servo_map import load_servo_map
from humotion.hardware.stream import VIRTUAL_LATENCY_MS, sample_targets, stream_motion
from humotion.hardware.timing import period_stats, use_realtime_priority
from humotion.hardware.virtual_bus import VirtualBusProcess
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


def naive_baseline(servo_map, port: str, rate: float, seconds: float) -> dict:
    """The common loop: work, then sleep(period - elapsed). Same link, same bus."""
    link = ServoLink(servo_map, port, latency_timer_ms=VIRTUAL_LATENCY_MS)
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


def fault_drill(servo_map, latency_ms: float, rate: float, baud: int) -> dict:
    """Drop servo 11's reply mid-stream (virtual bus in this process, modelling an adapter at
    ``latency_ms``) and time the stop: from the start of the faulted cycle to the broadcast
    torque off being sent."""
    from humotion.errors import HardwareError
    from humotion.hardware.virtual_bus import VirtualServoBus

    motion = constructed_motion(servo_map, 3.0)
    with VirtualServoBus(servo_map.ids, baudrate=baud, record=True, latency_ms=latency_ms) as bus:
        bus.drop_reply(11, after=12 + 150)  # setup replies, then 150 cycles
        link = ServoLink(servo_map, bus.port, baudrate=baud, latency_timer_ms=latency_ms)
        try:
            stream_motion(motion, link, servo_map=servo_map, rate_hz=rate, settle_s=0.1, on_end="torque_off")
            return {"stopped": "completed (no fault?)"}
        except HardwareError as e:
            report = e.report
        finally:
            link.close()
        bus.wait_idle()
        packets = bus.instructions()
    last_read = max(i for i, p in enumerate(packets) if p.name == "SYNC_READ")
    after = [p.name for p in packets[last_read + 1:]]
    return {"fault_cycle": report.fault_cycle, "fault_to_stop_ms": report.fault_to_stop_ms,
            "timeout_ms": report.status_timeout_ms,
            "after_fault": after, "message": report.fault}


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
    # The bus asks for SCHED_FIFO itself; the AF_UNIX socket, as `humotion stream --virtual`.
    bus = VirtualBusProcess(servo_map.ids, baudrate=args.baud, latency_ms=VIRTUAL_LATENCY_MS, realtime=args.realtime)
    bus.start()
    realtime = args.realtime and use_realtime_priority()
    try:
        motion = constructed_motion(servo_map, args.seconds)
        link = ServoLink(servo_map, bus.port, baudrate=args.baud, latency_timer_ms=VIRTUAL_LATENCY_MS)
        t = time.monotonic()
        cpu = time.process_time()
        with tempfile.TemporaryDirectory() as tmp:
            report = stream_motion(motion, link, servo_map=servo_map, rate_hz=args.rate, settle_s=0.1,
                                   log_path=Path(tmp) / "log.npz", accept_degraded=True)
            wall, cpu = time.monotonic() - t, time.process_time() - cpu
            with np.load(Path(tmp) / "log.npz") as log:
                slope = _slope(log["t"], log["deadline"])
        link.close()
        base_s = args.baseline_seconds or min(args.seconds, 15.0)
        base = naive_baseline(servo_map, bus.port, args.rate, base_s)
    finally:
        bus.stop()
    drills = {lat: fault_drill(servo_map, lat, args.rate, args.baud) for lat in (16.0, 1.0)}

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
          f"rms {report.rms_tracking_error_rad:.4f} rad; goals clamped {report.goals_clamped}")
    print(f"  CPU               {cpu / wall * 100:.0f}% of one core for the streaming process")
    print(f"  baseline (sleep(period - elapsed), {base['cycles']} cycles): rate {base['achieved_rate_hz']:.3f} Hz, "
          f"jitter p99 {base['period_jitter_p99_ms']:.3f} ms, drift {base['drift_ms']:+.1f} ms "
          f"({base['slope_ms_per_min']:+.1f} ms/min)")
    print(f"  ratio             drift slope ours {slope:+.3f} ms/min vs baseline {base['slope_ms_per_min']:+.1f} ms/min; "
          f"jitter p99 ours/baseline {report.period_jitter_p99_ms / max(base['period_jitter_p99_ms'], 1e-9):.2f}")
    for lat, d in drills.items():
        if "fault_to_stop_ms" not in d:
            print(f"  fault drill       latency {lat:g} ms: {d}")
            continue
        print(f"  fault drill       servo 11 reply dropped, latency timer {lat:g} ms: torque off sent "
              f"{d['fault_to_stop_ms']:.1f} ms after the faulted cycle began (status timeout {d['timeout_ms']:.1f} ms) "
              f"({d['fault_to_stop_ms'] / period_ms:.2f} periods); after it the bus got {d['after_fault']}")
    ok = (report.stopped_reason == "completed" and report.period_jitter_p99_ms <= 1.0
          and abs(report.drift_ms) < period_ms and abs(report.achieved_rate_hz - args.rate) < 0.01 * args.rate)
    print(f"  targets           {'met' if ok else 'NOT met'}")
    if args.json:
        from humotion.fileio import write_json

        write_json(args.json, {"report": report.to_dict(), "baseline": base, "wall_s": wall, "realtime": realtime,
                               "fault_drills": drills,
                               "cpu_fraction": cpu / wall, "drift_slope_ms_per_min": slope, "targets_met": ok})
    return 0


if __name__ == "__main__":
    sys.exit(main())
