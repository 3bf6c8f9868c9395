"""Benchmark: the round trip of one streaming cycle's SYNC_READ to the virtual bus in a child
process, per transport (AF_UNIX socket, loopback TCP, pty).

Each transport gets its own :class:`~humotion.hardware.virtual_bus.VirtualBusProcess` with 20
servos and no adapter latency modelled (only the transport and the wire time are measured);
:meth:`~humotion.hardware.link.ServoLink.read_present` (the real dynamixel_sdk, Protocol 2.0
bytes) is timed from the instruction to the last of the 20 status packets. The trips are paced
at the control period (the bus wakes from an idle ``select`` each time, as in a stream) and
interleaved in rounds over the transports, so a change of the machine's load hits all three.
Baseline in the same process: the pty (the bus's transport before issue 13) and TCP (what
``humotion stream --virtual`` and the soak used before it).

    python benchmarks/virtual_bus_latency.py [--trips 2000] [--realtime]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from humotion.hardware.link import ServoLink
from humotion.hardware.servo_map import load_servo_map
from humotion.hardware.timing import MonotonicClock, use_realtime_priority
from humotion.hardware.virtual_bus import TRANSPORTS, VirtualBusProcess


def round_trips_ms(link: ServoLink, trips: int, period_s: float, clock: MonotonicClock) -> list[float]:
    """``trips`` SYNC_READ round trips of ``link``, one per ``period_s``, in ms."""
    out = []
    deadline = clock.now()
    for _ in range(trips):
        deadline += period_s
        clock.sleep_until(deadline)
        t = time.perf_counter()
        link.read_present()
        out.append((time.perf_counter() - t) * 1e3)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trips", type=int, default=2000, help="round trips per transport")
    parser.add_argument("--rounds", type=int, default=10, help="interleaved rounds the trips are split into")
    parser.add_argument("--rate", type=float, default=125.0, help="trips per second")
    parser.add_argument("--realtime", action="store_true", help="this process and the bus processes under SCHED_FIFO")
    args = parser.parse_args(argv)

    servo_map = load_servo_map()
    realtime = args.realtime and use_realtime_priority()
    buses, links = {}, {}
    try:
        for name in TRANSPORTS:
            buses[name] = VirtualBusProcess(servo_map.ids, baudrate=servo_map.baudrate, latency_ms=0.0,
                                            realtime=args.realtime, transport=name)
            buses[name].start()
            links[name] = ServoLink(servo_map, buses[name].port, latency_timer_ms=100.0)  # never times out here
            links[name].open()
            links[name].identify()
            links[name].configure()  # the map's Return Delay Time, as a stream sets it
        load = [os.getloadavg()[0]]
        trips = {name: [] for name in TRANSPORTS}
        clock = MonotonicClock()
        per_round = max(1, args.trips // args.rounds)
        for _ in range(args.rounds):
            for name in TRANSPORTS:
                trips[name] += round_trips_ms(links[name], per_round, 1.0 / args.rate, clock)
            load.append(os.getloadavg()[0])
    finally:
        for name in links:
            links[name].close()
        for bus in buses.values():
            bus.stop()

    bytes_ = (14 + len(servo_map.ids)) + 15 * len(servo_map.ids)
    print(f"virtual_bus_latency: SYNC_READ of {len(servo_map.ids)} servos (4 bytes each) through dynamixel_sdk to "
          f"the bus in a child process, {per_round * args.rounds} trips per transport at {args.rate:g} Hz in "
          f"{args.rounds} interleaved rounds; {os.cpu_count()} CPUs, load {min(load):.1f}-{max(load):.1f}; "
          f"scheduling {'SCHED_FIFO' if realtime else 'normal'}; wire time {bytes_ * 10 / servo_map.baudrate * 1e3:.3f} "
          f"ms at {servo_map.baudrate} bit/s, no adapter latency")
    stats = {}
    for name in TRANSPORTS:
        t = np.asarray(trips[name])
        stats[name] = (np.percentile(t, 50), np.percentile(t, 99), np.percentile(t, 99.9), t.max())
        print(f"  {name:<5s} p50 {stats[name][0]:.3f} ms, p99 {stats[name][1]:.3f} ms, "
              f"p99.9 {stats[name][2]:.3f} ms, max {stats[name][3]:.3f} ms; over 8 ms: {(t > 8.0).sum()}, "
              f"over 16 ms: {(t > 16.0).sum()}")
    for base in ("pty", "tcp"):
        print(f"  unix vs {base}: p50 {stats[base][0] / stats['unix'][0]:.2f}x, p99 {stats[base][1] / stats['unix'][1]:.2f}x, "
              f"max {stats[base][3] / stats['unix'][3]:.2f}x faster")
    return 0


if __name__ == "__main__":
    sys.exit(main())
