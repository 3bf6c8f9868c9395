"""Benchmark: a long stream (default 30 minutes) to 20 virtual servos, looking for faults,
timing decay and memory growth.

Streams a constructed 20-joint motion with :func:`humotion.hardware.stream.stream_motion`
through the official dynamixel_sdk to the virtual Protocol 2.0 bus in a child process
(:class:`~humotion.hardware.virtual_bus.VirtualBusProcess` on its default AF_UNIX socket;
1 ms adapter latency modelled, the link's status timeout derived from it and the cycle:
16 ms at 125 Hz), with every module the
``humotion`` CLI loads imported first (torch included: ~210,000 objects for the garbage
collector), as ``humotion stream --virtual`` runs.

Figures: faults, achieved rate, p99 / max period jitter, longest period, overruns and skipped
cycles, the load average (sampled every 10 s), the replies the bus process itself wrote over
2 ms late (its own stalls, with their times: a fault is explained by them or not), resident
memory (sampled every 10 s) at the start of streaming and at the end, Python
garbage collections during the stream and their longest pause; and, as the baseline measured
in the same process before the stream, what one full collection costs here (the pause the
stream keeps out of its loop; issue 13: one at 179 s of a 300 s stream took 164 ms).

Targets (issue 13): 0 faults, rate within 0.1 % of 125 Hz, p99 jitter <= 1 ms with
``--realtime``, memory growth <= 5 MB.

    python benchmarks/hardware_soak.py --realtime              # 30 minutes
    python benchmarks/hardware_soak.py --minutes 2 --realtime  # shorter
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import os
import sys
import tempfile
import threading
import time

from hardware_stream import constructed_motion

from humotion.hardware.link import ServoLink
from humotion.hardware.servo_map import load_servo_map
from humotion.hardware.stream import VIRTUAL_LATENCY_MS, stream_motion
from humotion.hardware.timing import pin_to_cpus, use_realtime_priority
from humotion.hardware.virtual_bus import TRANSPORTS, VirtualBusProcess


def rss_mb() -> float:
    """Resident memory of this process, MB (from /proc/self/statm)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


class MemorySampler:
    """Samples :func:`rss_mb` every ``every_s`` seconds in a thread: ``samples`` of (t, MB),
    and the 1-minute load average in ``loads``."""

    def __init__(self, every_s: float = 10.0):
        self.every_s = every_s
        self.samples: list[tuple[float, float]] = []
        self.loads: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        t0 = time.monotonic()
        while not self._stop.wait(self.every_s):
            self.samples.append((time.monotonic() - t0, rss_mb()))
            self.loads.append(os.getloadavg()[0])

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


class GcWatch:
    """Counts garbage collections, and their longest pause, that run while the automatic
    collector is off, i.e. inside the stream (its own collection before the first cycle,
    with the collector still on, is not counted)."""

    def __init__(self):
        self.collections = 0
        self.longest_ms = 0.0
        self._t = 0.0

    def __call__(self, phase, info):
        if phase == "start":
            self._t = time.perf_counter()
            return
        if gc.isenabled():
            return
        self.collections += 1
        self.longest_ms = max(self.longest_ms, (time.perf_counter() - self._t) * 1e3)

    def __enter__(self):
        gc.callbacks.append(self)
        return self

    def __exit__(self, *exc):
        gc.callbacks.remove(self)


def read_late_replies(path: str, t0: float) -> list[tuple[float, float]]:
    """The bus process's late-reply notes: (seconds since ``t0`` on the shared monotonic
    clock, ms late)."""
    with open(path) as f:
        return [(float(t) - t0, float(ms)) for t, ms in (line.split() for line in f if line.strip())]


def full_collection_ms(repeats: int = 3) -> float:
    """Median time of a full ``gc.collect()`` in this process, ms."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        gc.collect()
        times.append((time.perf_counter() - t) * 1e3)
    return sorted(times)[len(times) // 2]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="minutes of motion to stream")
    parser.add_argument("--rate", type=float, default=125.0)
    parser.add_argument("--realtime", action="store_true",
                        help="run the stream and the bus process under SCHED_FIFO (root / CAP_SYS_NICE)")
    parser.add_argument("--timeout-cycles", type=float, default=None,
                        help="status timeout in control periods (default: the servo map's, 2)")
    parser.add_argument("--transport", choices=TRANSPORTS, default="unix",
                        help="how the bus process is reached (tcp: what the soak used before the AF_UNIX socket)")
    parser.add_argument("--cpu", type=int, default=-1,
                        help="pin this process and the bus process both to this CPU (default -1: not pinned)")
    parser.add_argument("--no-cli-imports", action="store_true",
                        help="do not import what the humotion CLI imports (torch) first")
    parser.add_argument("--json", help="also write the figures here")
    args = parser.parse_args(argv)

    if not args.no_cli_imports:
        from humotion.pipeline.cli import build_parser

        build_parser()  # every stage's CLI, as `humotion stream` loads them
    objects = len(gc.get_objects())
    collect_ms = full_collection_ms()
    servo_map = load_servo_map()
    if args.timeout_cycles is not None:
        servo_map = dataclasses.replace(servo_map, status_timeout_cycles=args.timeout_cycles)
    seconds = args.minutes * 60.0
    motion = constructed_motion(servo_map, seconds)
    cpu = args.cpu
    pinned = cpu >= 0 and pin_to_cpus([cpu])
    late_fd, late_path = tempfile.mkstemp(prefix="soak-late-", suffix=".txt")
    os.close(late_fd)
    bus = VirtualBusProcess(servo_map.ids, baudrate=servo_map.baudrate, latency_ms=VIRTUAL_LATENCY_MS,
                            realtime=args.realtime, transport=args.transport, late_log=late_path,
                            cpus=[cpu] if pinned else None)
    bus.start()
    link = ServoLink(servo_map, bus.port, latency_timer_ms=VIRTUAL_LATENCY_MS)
    realtime = args.realtime and use_realtime_priority()
    wall = time.monotonic()
    try:
        with MemorySampler() as memory, GcWatch() as watch:
            report = stream_motion(motion, link, servo_map=servo_map, rate_hz=args.rate, settle_s=0.1,
                                   raise_on_fault=False, realtime=args.realtime, accept_degraded=True)
            ended = time.monotonic() - wall  # within a few ms of a fault (the safe stop is one write)
    finally:
        link.close()
        bus.stop()
    late = read_late_replies(late_path, wall)
    os.unlink(late_path)
    wall = time.monotonic() - wall

    samples = [m for t, m in memory.samples if t >= 30.0] or [m for _, m in memory.samples] or [rss_mb()]
    mem_start, mem_end, mem_max = samples[0], samples[-1], max(samples)
    growth = mem_end - mem_start
    faults = 0 if report.stopped_reason in ("completed", "degraded") else 1
    rate_err = abs(report.achieved_rate_hz - args.rate) / args.rate
    period_ms = 1e3 / args.rate
    print(f"hardware_soak: {len(servo_map.servos)} servos, {args.rate:g} Hz, {servo_map.baudrate} bit/s, virtual bus "
          f"in a child process over {args.transport} ({VIRTUAL_LATENCY_MS:g} ms adapter latency), "
          f"{os.cpu_count()} CPUs, load {min(memory.loads, default=os.getloadavg()[0]):.1f}-"
          f"{max(memory.loads, default=os.getloadavg()[0]):.1f} (1-min average, every 10 s), "
          f"{f'both processes on CPU {cpu}' if pinned else 'not pinned'}, scheduling {'SCHED_FIFO' if realtime else 'normal'}, "
          f"{objects} Python objects alive (CLI imports {'off' if args.no_cli_imports else 'on'})")
    print(f"  streamed          {report.cycles} cycles ({report.motion_cycles} of motion) in {wall / 60:.1f} min, "
          f"stopped: {report.stopped_reason}" + (f" ({report.degraded_reason})" if report.degraded_reason else ""))
    print(f"  faults            {faults}" + (f": {report.fault} ({report.fault_phase}, cycle {report.fault_cycle})"
                                             if faults else ""))
    if faults:
        print(f"  fault at          {ended:.2f} s on the clock of the late-reply notes below "
              f"(the stream's own span: {report.duration_s:.2f} s)")
    worst = sorted(late, key=lambda x: -x[1])[:5]
    print(f"  bus process late  {len(late)} replies written over 2 ms after due"
          + ("; worst: " + ", ".join(f"{ms:.1f} ms at {t:.1f} s" for t, ms in sorted(worst)) if late else ""))
    if faults:
        near = [f"{ms:.1f} ms at {t:.2f} s" for t, ms in late if abs(t - ended) <= 2.0]
        print(f"  bus late near it  {', '.join(near) if near else 'none within 2 s of the fault'}")
    print(f"  achieved rate     {report.achieved_rate_hz:.3f} Hz ({100 * rate_err:.3f} % off {args.rate:g})")
    print(f"  period jitter     p99 {report.period_jitter_p99_ms:.3f} ms, max {report.period_jitter_max_ms:.3f} ms")
    print(f"  longest period    {report.period_max_ms:.3f} ms ({report.period_max_ms / period_ms:.2f} periods); "
          f"overruns {report.overruns}, skipped {report.skipped_cycles}; drift {report.drift_ms:+.3f} ms")
    print(f"  status timeout    {report.status_timeout_ms:.1f} ms ({report.status_timeout_ms / period_ms:.2f} periods)")
    print(f"  bus time / cycle  mean {report.bus_time_mean_ms:.3f} ms, p99 {report.bus_time_p99_ms:.3f} ms "
          f"(physical minimum {report.bus_physical_min_ms:.3f} ms)")
    print(f"  memory (RSS)      {mem_start:.1f} MB at the start of streaming, {mem_end:.1f} MB at the end "
          f"(growth {growth:+.2f} MB, max {mem_max:.1f} MB, {len(memory.samples)} samples)")
    print(f"  garbage collector {watch.collections} collections inside the stream (longest {watch.longest_ms:.1f} ms); "
          f"baseline, same process: a full collection takes {collect_ms:.1f} ms "
          f"({collect_ms / report.status_timeout_ms:.1f}x the status timeout)")
    targets = {
        "0 faults": faults == 0,
        "rate within 0.1 %": rate_err <= 0.001,
        "p99 jitter <= 1 ms": report.period_jitter_p99_ms <= 1.0,
        "memory growth <= 5 MB": growth <= 5.0,
    }
    print("  targets           " + ", ".join(f"{k}: {'met' if v else 'NOT met'}" for k, v in targets.items())
          + ("" if realtime else " (the jitter target is for --realtime)"))
    if args.json:
        from humotion.fileio import write_json

        write_json(args.json, {"report": report.to_dict(), "wall_s": wall, "realtime": realtime,
                               "memory_samples": memory.samples, "memory_growth_mb": growth,
                               "load_samples": memory.loads, "bus_late_replies": late, "cpu": cpu if pinned else None,
                               "gc_collections": watch.collections, "gc_longest_ms": watch.longest_ms,
                               "full_collection_ms": collect_ms, "targets": targets})
    return 0 if all(targets.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
