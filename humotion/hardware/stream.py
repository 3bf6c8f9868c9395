"""Stream a :class:`~humotion.motion.robot_motion.RobotMotion` to the servos at a fixed rate.

:func:`stream_motion` is the one call the pipeline makes::

    report = stream_motion(robot_motion, "virtual")            # or "dry-run", "/dev/ttyUSB0", a Link

Sequence: ping and identify every mapped servo (nothing moves before), configure them
(torque off, position mode, return delay, profile), read where they are, set each goal to
that position, torque on, move
slowly to the first frame (``approach_speed``) and settle, stream the motion sampled at the
control rate (default 125 Hz, the OP3's 8 ms cycle) by linear interpolation of its frames,
settle on the last frame, then hold the final pose or torque off (``on_end``, default hold: a
standing robot that goes limp falls). Each cycle is one SYNC_WRITE of
goal positions and one SYNC_READ of present positions; cycle ``k`` starts at
``t0 + k * period`` on the monotonic clock (no drift). A cycle that misses its whole slot
counts as an overrun: in the motion the loop skips to the current slot (the motion stays on
time, never caught up in a burst); in the slow approach and settle phases it shifts the
schedule instead, so the approach is never cut short.

Safety: every goal passes :class:`~humotion.hardware.safety.GoalLimiter` (limits, per-cycle
speed cap). On a communication fault (timeout, CRC error, missing servo, hardware error) the
loop sends no further goal: the very next bus action is the safe stop (hold: nothing more is
sent, each servo keeps the last goal it got; torque_off: one broadcast torque off, then every
servo's Torque Enable read back, :meth:`~humotion.hardware.link.Link.safe_stop`), and
:class:`~humotion.errors.HardwareError` is raised with the report attached as ``err.report``.
SIGINT, SIGTERM and SIGHUP (:mod:`humotion.hardware.signals`) do the same and re-raise
KeyboardInterrupt (with ``.report``, whose ``stop_signal`` names the signal). A torque off
that cannot be confirmed on every servo is said so in ``end_action`` and ``torque_state``, and
a run that had otherwise ended well is then a fault (``fault_phase`` "after streaming").

A run that completes but falls below ``min_rate_fraction`` of the asked rate, or skips more
than ``max_skipped_fraction`` of its motion cycles, is ``"degraded"``, not ``"completed"``.

With ``progress``, a bar on stderr follows the cycles (:class:`humotion.progress.Watch`): a
background thread at normal priority reads the cycle counter five times a second, so the loop
itself does no terminal I/O and no extra work.

The loop runs with the cyclic garbage collector frozen (:func:`~humotion.hardware.timing.
no_gc_pauses`) and keeps no per-cycle record unless a log file is asked for
(:class:`~humotion.hardware.cycle_stats.CycleStats` holds the report's figures in fixed memory).

Tracking error is ``|present - goal|`` with the goal sent in the same cycle, so it includes
one cycle of lag plus the servo's own response.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from humotion.errors import HardwareError, InputError
from humotion.fileio import atomic_write, write_json
from humotion.hardware.cycle_stats import CycleStats
from humotion.hardware.link import DryRunLink, Link, ServoLink
from humotion.hardware.safety import GoalLimiter
from humotion.hardware.servo_map import ServoMap, load_servo_map
from humotion.hardware.signals import StopSignals
from humotion.hardware.timing import (
    Clock,
    MonotonicClock,
    SimulatedClock,
    no_gc_pauses,
    restore_normal_priority,
    use_realtime_priority,
)
from humotion.progress import Watch

APPROACH, SETTLE, MOTION = 0, 1, 2
PHASE_NAMES = {APPROACH: "approach", SETTLE: "settle", MOTION: "motion"}
# A present position this far outside the limits refuses to start (pose the robot first).
START_TOLERANCE_RAD = 0.1
# The adapter latency the "virtual" target models (a U2D2 with its latency timer at 1 ms, as
# the OP3 runs it) and its link assumes: the status timeout is then ~11.5 ms at 125 Hz.
VIRTUAL_LATENCY_MS = 1.0
# Below this fraction of the asked rate, or skipping more than this fraction of the motion's
# cycles, a run that reached its end is "degraded".
MIN_RATE_FRACTION = 0.95
MAX_SKIPPED_FRACTION = 0.01


@dataclass
class StreamReport:
    """What a stream did. Times in ms unless named _s, angles in radians.

    ``stopped_reason`` is ``"completed"``, ``"degraded"`` (it reached the end, but below
    ``min_rate_fraction`` of the rate or skipping too many cycles: ``degraded_reason`` says
    which; ``degraded_accepted`` when the caller accepted that), ``"interrupted"`` (SIGINT,
    SIGTERM or SIGHUP: ``stop_signal`` names it) or ``"fault"``: then ``fault`` holds the
    message, ``fault_phase`` where it happened (``"before streaming"`` for ping, configure and
    the start checks; else ``"approach"``, ``"settle"`` or ``"motion"``) and ``fault_cycle``
    the 0-based number, in executed order, of the cycle it happened in (None before
    streaming; it equals ``cycles``, the cycles that completed); ``fault_to_stop_ms`` runs from
    that cycle's start to the stop going out, so it holds the status timeout. ``fault_phase``
    is ``"after streaming"`` (``fault_cycle`` None) when only the end's torque off failed to
    be confirmed.

    ``end_action`` says what the stop did; ``torque_state`` ({joint: "off" or why it is not
    known to be off}) what each servo's Torque Enable read back after a torque off (None
    where nothing was read back: hold, a dry run).

    ``goals_clamped`` counts goal values the limits changed (``targets_outside_limits``: the
    motion's samples outside them, known before the first cycle, worst in
    ``targets_outside_worst``); ``goals_out_of_limits`` counts goals refused because their
    ticks fell outside the servo's bounds (never sent; 0 unless the limiter is broken).
    """

    target: str
    robot: str
    rate_hz: float
    cycles: int = 0
    motion_cycles: int = 0
    approach_cycles: int = 0
    achieved_rate_hz: float = 0.0
    period_jitter_p99_ms: float = 0.0
    period_jitter_max_ms: float = 0.0
    period_max_ms: float = 0.0
    lateness_p99_ms: float = 0.0
    drift_ms: float = 0.0
    overruns: int = 0
    skipped_cycles: int = 0
    max_tracking_error_rad: float = 0.0
    rms_tracking_error_rad: float = 0.0
    max_tracking_error_joint: str = ""
    goals_out_of_limits: int = 0
    goals_clamped: int = 0
    goals_speed_capped: int = 0
    bus_time_mean_ms: float = 0.0
    bus_time_p99_ms: float = 0.0
    bus_physical_min_ms: float = 0.0
    bytes_sent: int = 0
    bytes_received: int = 0
    duration_s: float = 0.0
    stopped_reason: str = "not started"
    degraded_reason: str | None = None
    degraded_accepted: bool = False
    stop_signal: str | None = None
    fault: str | None = None
    fault_phase: str | None = None
    fault_cycle: int | None = None
    fault_to_stop_ms: float | None = None
    targets_outside_limits: int = 0
    targets_outside_worst: str | None = None
    status_timeout_ms: float | None = None
    end_action: str = ""
    torque_state: dict | None = None
    realtime: bool = False
    unmapped_joints: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        finished = self.stopped_reason == "completed" or (self.stopped_reason == "degraded" and self.degraded_accepted)
        return finished and self.goals_out_of_limits == 0

    def to_dict(self) -> dict:
        return asdict(self)

    def save(self, path) -> Path:
        return write_json(path, self.to_dict())


class CycleLog:
    """The full per-cycle record, kept only when a log file is asked for: start and deadline
    (s), phase, goal and present (N, J) radians, bus time (s) of the SYNC_WRITE + SYNC_READ.

    Its arrays are allocated up front for ``capacity`` cycles (the schedule's length: a cycle
    that is skipped is never executed), so the loop appends nothing: 345 bytes per cycle for
    20 joints, 43 kB/s at 125 Hz.
    """

    def __init__(self, joints, capacity: int = 0):
        self.joints = tuple(joints)
        j = len(self.joints)
        self.n = 0
        self._starts = np.zeros(capacity)
        self._deadlines = np.zeros(capacity)
        self._phases = np.zeros(capacity, np.int8)
        self._goals = np.zeros((capacity, j))
        self._present = np.zeros((capacity, j))
        self._bus = np.zeros(capacity)

    def add(self, start: float, deadline: float, phase: int, goal, present, bus_s: float) -> None:
        i = self.n
        self._starts[i], self._deadlines[i], self._phases[i], self._bus[i] = start, deadline, phase, bus_s
        self._goals[i] = goal
        self._present[i] = present
        self.n = i + 1

    def arrays(self) -> dict[str, np.ndarray]:
        n = self.n
        t0 = self._starts[0] if n else 0.0
        return {
            "t": self._starts[:n] - t0,
            "deadline": self._deadlines[:n] - t0,
            "phase": self._phases[:n].copy(),
            "goal": self._goals[:n].copy(),
            "present": self._present[:n].copy(),
            "bus_time": self._bus[:n].copy(),
            "joint_names": np.array(self.joints, dtype=str),
        }

    def save(self, path) -> Path:
        """``.npz`` (arrays above) or ``.csv`` (one row per cycle), written atomically."""
        path = Path(path)
        a = self.arrays()
        if path.suffix == ".npz":
            atomic_write(path, lambda f: np.savez(f, **a))
            return path
        header = ["t_s", "phase", "bus_ms"] + [f"goal_{n}" for n in self.joints] + [f"present_{n}" for n in self.joints]
        rows = [",".join(header)]
        for k in range(len(a["t"])):
            vals = [f"{a['t'][k]:.6f}", PHASE_NAMES[int(a["phase"][k])], f"{a['bus_time'][k] * 1e3:.3f}"]
            vals += [f"{v:.5f}" for v in a["goal"][k]] + [f"{v:.5f}" for v in a["present"][k]]
            rows.append(",".join(vals))
        atomic_write(path, lambda f: f.write("\n".join(rows) + "\n"), mode="w")
        return path


def sample_targets(robot_motion, servo_map: ServoMap, rate_hz: float) -> tuple[np.ndarray, list[str]]:
    """(N, J) joint angles (radians, servo-map order) at the control rate, by linear
    interpolation of the motion's frames. Frame i is shown at ``i / fps`` and lasts ``1 / fps``,
    so the samples cover the motion's ``duration`` (``T / fps``): N = ceil(duration * rate),
    the last frame held for its own duration (and always reached exactly). Also returns the
    motion's joints the map lacks.

    Raises InputError naming a mapped joint the motion does not have."""
    names = list(robot_motion.joint_names)
    cols = []
    for s in servo_map.servos:
        if s.joint not in names:
            raise InputError(f"the motion has no joint {s.joint!r} that the servo map drives "
                             f"(motion joints: {', '.join(names)})", field=s.joint)
        cols.append(names.index(s.joint))
    angles = robot_motion.joint_angles[:, cols]
    frames = angles.shape[0]
    if frames == 0:
        raise InputError("the motion has no frames", field="qpos")
    span = (frames - 1) / robot_motion.fps  # time of the last frame
    n = max(1, int(math.ceil(frames / robot_motion.fps * rate_hz - 1e-9)))
    t = np.arange(n) / rate_hz
    if t[-1] < span:
        t = np.append(t, span)
    src = np.arange(frames) / robot_motion.fps
    targets = np.stack([np.interp(t, src, angles[:, j]) for j in range(angles.shape[1])], axis=1)
    unmapped = [n_ for n_ in names if n_ not in servo_map.joints]
    return targets, unmapped


def ramp(start: np.ndarray, end: np.ndarray, speed: float, rate_hz: float) -> np.ndarray:
    """(N, J) straight-line targets from ``start`` to ``end`` (J,) at ``speed`` rad/s for the
    joint that moves most; the last row is ``end``."""
    dist = float(np.max(np.abs(end - start))) if len(start) else 0.0
    n = max(1, int(math.ceil(dist / speed * rate_hz)))
    s = np.arange(1, n + 1)[:, None] / n
    return start[None, :] + s * (end - start)[None, :]


def open_link(target, servo_map: ServoMap, *, baudrate: int | None = None, verbose: bool = False):
    """(link, cleanup) for a target: a :class:`Link`, ``"dry-run"``, ``"virtual"`` (a
    :class:`~humotion.hardware.virtual_bus.VirtualBusProcess`: the virtual chain in a child
    process on a private AF_UNIX socket, modelling a 1 ms adapter latency) or a port path.
    ``cleanup()`` closes what this call opened."""
    if isinstance(target, Link):
        return target, (lambda: None)
    if target == "dry-run":
        return DryRunLink(servo_map, verbose=verbose), (lambda: None)
    if target == "virtual":
        from humotion.hardware.virtual_bus import VirtualBusProcess

        bus = VirtualBusProcess(servo_map.ids, baudrate=baudrate or servo_map.baudrate, latency_ms=VIRTUAL_LATENCY_MS,
                                positions={s.id: s.to_ticks(0.0) for s in servo_map.servos})
        try:
            bus.start()
        except (OSError, RuntimeError) as e:
            raise HardwareError(f"cannot start the virtual servo bus: {e}") from None
        link = ServoLink(servo_map, bus.port, baudrate=baudrate, latency_timer_ms=VIRTUAL_LATENCY_MS)

        def cleanup():
            link.close()
            bus.stop()

        return link, cleanup
    link = ServoLink(servo_map, str(target), baudrate=baudrate)
    return link, link.close


def stream_motion(
    robot_motion,
    link_or_target="dry-run",
    *,
    servo_map: ServoMap | None = None,
    rate_hz: float | str | None = None,
    on_end: str | None = None,
    max_speed: float | None = None,
    mjcf=None,
    settle_s: float = 0.25,
    baudrate: int | None = None,
    clock: Clock | None = None,
    log_path=None,
    raise_on_fault: bool = True,
    realtime: bool = False,
    verbose: bool = False,
    accept_degraded: bool = False,
    min_rate_fraction: float = MIN_RATE_FRACTION,
    max_skipped_fraction: float = MAX_SKIPPED_FRACTION,
    progress: bool = False,
) -> StreamReport:
    """Stream ``robot_motion`` to ``link_or_target``; returns a :class:`StreamReport`.

    Args:
        robot_motion: a RobotMotion (its ``joint_names`` must cover the servo map).
        link_or_target: a :class:`Link`, ``"dry-run"``, ``"virtual"`` or a serial port path.
        servo_map: default the given link's map, else the bundled humo20 map; clamped to
            ``mjcf`` if given.
        rate_hz: control rate in Hz, or ``"motion"`` for the motion's own fps (default: the
            map's, 125 Hz, the OP3's 8 ms cycle).
        on_end: ``"hold"`` or ``"torque_off"`` (default: the map's, hold) at the end, on a stop
            signal, on a fault.
        max_speed: global cap on commanded joint speed, rad/s, on top of the map's per-joint ones.
        mjcf: MJCF whose joint ranges also clamp the goals.
        settle_s: hold time on the first and last frames.
        clock: default MonotonicClock (SimulatedClock for a dry run: instant).
        log_path: write the per-cycle log (.csv or .npz); only then is it kept in memory.
        raise_on_fault: raise HardwareError (with ``.report``) after the safe stop.
        realtime: run the loop under SCHED_FIFO (root / CAP_SYS_NICE; ignored where refused);
            the report's ``realtime`` says whether it was granted.
        accept_degraded: a degraded run still counts as done (``report.ok``); it is reported
            ``"degraded"`` all the same.
        min_rate_fraction, max_skipped_fraction: the degraded thresholds.
        progress: show a progress bar of the cycles on stderr (the CLI: when it is a terminal).
    """
    if servo_map is None:
        servo_map = link_or_target.servo_map if isinstance(link_or_target, Link) else load_servo_map()
    if mjcf is not None:
        servo_map = servo_map.clamped_to_mjcf(mjcf)
    rate = float(robot_motion.fps if rate_hz == "motion" else rate_hz or servo_map.control_rate_hz)
    if not (math.isfinite(rate) and 1.0 <= rate <= 1000.0):
        raise InputError(f"control rate must be 1..1000 Hz, got {rate_hz}", field="rate")
    on_end = on_end or servo_map.on_end
    if on_end not in ("torque_off", "hold"):
        raise InputError(f"on_end must be torque_off or hold, got {on_end!r}", field="on_end")
    motion_targets, unmapped = sample_targets(robot_motion, servo_map, rate)

    link, cleanup = open_link(link_or_target, servo_map, baudrate=baudrate, verbose=verbose)
    link.servo_map = servo_map  # a given link streams with these (maybe MJCF-clamped) limits
    link.set_rate(rate)
    if clock is None:
        clock = SimulatedClock() if isinstance(link, DryRunLink) else MonotonicClock()
    target_name = link_or_target if isinstance(link_or_target, str) else link.name
    report = StreamReport(target=str(target_name), robot=servo_map.robot, rate_hz=rate, unmapped_joints=unmapped)
    if isinstance(link, ServoLink):
        report.status_timeout_ms = link.status_timeout_ms(15 * len(servo_map.servos))
    stats = CycleStats(servo_map.joints, 1.0 / rate, MOTION)
    log = CycleLog(servo_map.joints) if log_path is not None else None
    limiter = None
    error: BaseException | None = None
    cycle = _Cycle()
    report.realtime = bool(realtime) and not isinstance(link, DryRunLink) and use_realtime_priority()
    with no_gc_pauses(), StopSignals() as stops:
        try:
            link.open()
            link.identify()
            link.configure()  # may narrow tick limits to the servos' own
            limiter = GoalLimiter(link.servo_map, 1.0 / rate, max_speed=max_speed)
            _count_targets_outside(report, motion_targets, limiter, link.servo_map)
            present = _present_radians(link)
            _check_start_pose(link.servo_map, present, limiter)
            limiter.reset(present)
            # Goal = where each horn is (inside the limits) before torque on, so a goal left in a
            # servo from an earlier session can never make it jump.
            link.write_goals(limiter.to_ticks(limiter.previous))
            link.torque_on()
            targets, speeds, phases = _schedule(limiter.previous, motion_targets, link.servo_map, rate, settle_s)
            if log is not None:
                log = CycleLog(servo_map.joints, capacity=len(targets))
            # The bar's thread is started from this (maybe SCHED_FIFO) thread: it goes back to normal.
            with Watch(lambda: stats.cycles, len(targets), "stream", enabled=progress, on_start=restore_normal_priority):
                _run_cycles(link, limiter, targets, speeds, phases, clock, 1.0 / rate, stats, log, report, cycle)
            report.stopped_reason = "completed"
        except HardwareError as e:
            report.stopped_reason, report.fault = "fault", str(e)
            error = e
        except KeyboardInterrupt as e:
            report.stopped_reason = "interrupted"
            error = e
        except BaseException as e:
            report.stopped_reason, report.fault = "fault", f"{type(e).__name__}: {e}"
            error = e
        finally:
            stops.disarm()  # a second signal must not cut the stop short
            sent_at = []
            outcome = link.safe_stop(on_end, on_sent=lambda: sent_at.append(clock.now()))
            if report.stopped_reason == "fault":
                report.fault_cycle = cycle.index
                report.fault_phase = "before streaming" if cycle.index is None else PHASE_NAMES[cycle.phase]
                if cycle.start is not None:
                    report.fault_to_stop_ms = (sent_at[0] - cycle.start) * 1e3
            error = _record_stop(report, outcome, link.servo_map, error)
            cleanup()
            if report.realtime:
                restore_normal_priority()
    report.stop_signal = stops.received
    _fill_report(report, stats, limiter, link)
    if report.stopped_reason == "completed":
        _judge_timing(report, min_rate_fraction, max_skipped_fraction, accept_degraded)
    if log is not None:
        log.save(log_path)
    if error is not None and (raise_on_fault or not isinstance(error, HardwareError)):
        error.report = report
        raise error
    return report


def _record_stop(report: StreamReport, outcome, servo_map: ServoMap, error):
    """Put the stop's outcome in the report. A torque off not confirmed on every servo makes a
    run that had ended well a fault: returns the error to raise (``error`` if there was one)."""
    report.end_action = outcome.action
    if outcome.torque is not None:
        report.torque_state = {servo_map.by_id(i).joint: state for i, state in outcome.torque.items()}
    if not outcome.unconfirmed or error is not None:
        return error
    report.stopped_reason, report.fault = "fault", f"torque state unconfirmed after the stop: {outcome.action}"
    report.fault_phase = "after streaming"
    return HardwareError(report.fault)


@dataclass
class _Cycle:
    """The running cycle, for the fault report: executed index (None before the first), start, phase."""

    index: int | None = None
    start: float | None = None
    phase: int = APPROACH


def _count_targets_outside(report: StreamReport, targets: np.ndarray, limiter: GoalLimiter, servo_map) -> None:
    """Count the motion's (N, J) samples more than a tick outside the effective limits
    (they will be clamped)."""
    excess = limiter.excess(targets)
    excess[excess <= limiter.tolerance] = 0.0
    report.targets_outside_limits = int(np.count_nonzero(excess))
    if report.targets_outside_limits:
        k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
        s = servo_map.servos[j]
        report.targets_outside_worst = (f"{s.joint} at {targets[k, j]:.3f} rad, limits "
                                        f"[{limiter.lower[j]:.3f}, {limiter.upper[j]:.3f}]")


def _judge_timing(report: StreamReport, min_rate_fraction: float, max_skipped_fraction: float,
                  accept: bool) -> None:
    """Mark a run that reached its end too slowly, or skipping too much, ``"degraded"``."""
    reasons = []
    if report.achieved_rate_hz < min_rate_fraction * report.rate_hz:
        reasons.append(f"ran at {report.achieved_rate_hz:.1f} Hz, below {100 * min_rate_fraction:g} % of the "
                       f"asked {report.rate_hz:g} Hz")
    slots = report.motion_cycles + report.skipped_cycles
    if slots and report.skipped_cycles > max_skipped_fraction * slots:
        reasons.append(f"skipped {report.skipped_cycles} of {slots} motion cycles "
                       f"(more than {100 * max_skipped_fraction:g} %)")
    if reasons:
        report.stopped_reason, report.degraded_reason = "degraded", "; ".join(reasons)
        report.degraded_accepted = bool(accept)


def _present_radians(link: Link) -> np.ndarray:
    rad = link.read_present_radians()
    return np.array([rad[s.joint] for s in link.servo_map.servos], dtype=np.float64)


def _check_start_pose(servo_map: ServoMap, present: np.ndarray, limiter: GoalLimiter) -> None:
    outside = [(s, q) for s, q, lo, hi in zip(servo_map.servos, present, limiter.lower, limiter.upper)
               if q < lo - START_TOLERANCE_RAD or q > hi + START_TOLERANCE_RAD]
    if outside:
        what = "; ".join(f"{s.joint} (servo {s.id}) at {q:.2f} rad, limits [{s.limits[0]:.2f}, {s.limits[1]:.2f}]"
                         for s, q in outside)
        raise HardwareError(f"refusing to start: joints outside their limits: {what}; pose the robot inside first")


def _schedule(start, motion_targets, servo_map: ServoMap, rate: float, settle_s: float):
    """Concatenate approach (slow ramp to the first frame), settle, motion, settle:
    (N, J) targets, (N,) speed caps (rad/s), (N,) phases."""
    first = np.clip(motion_targets[0], *_limits(servo_map))
    approach = ramp(start, first, servo_map.approach_speed, rate)
    settle = max(1, int(round(settle_s * rate)))
    parts = [
        (approach, servo_map.approach_speed, APPROACH),
        (np.repeat(motion_targets[:1], settle, axis=0), servo_map.approach_speed, SETTLE),
        (motion_targets, np.inf, MOTION),
        (np.repeat(motion_targets[-1:], settle, axis=0), np.inf, SETTLE),
    ]
    targets = np.concatenate([p[0] for p in parts])
    speeds = np.concatenate([np.full(len(p[0]), p[1]) for p in parts])
    phases = np.concatenate([np.full(len(p[0]), p[2], dtype=np.int8) for p in parts])
    return targets, speeds, phases


def _limits(servo_map: ServoMap):
    lim = np.array([s.limits for s in servo_map.servos])
    return lim[:, 0], lim[:, 1]


def _run_cycles(link, limiter, targets, speeds, phases, clock, period, stats, log, report, cycle) -> None:
    servos = link.servo_map.servos
    n = len(targets)
    last_motion = int(np.flatnonzero(phases == MOTION)[-1])
    t0 = clock.now() + period
    k = 0
    while k < n:
        deadline = t0 + k * period
        clock.sleep_until(deadline)
        start = clock.now()
        phase = int(phases[k])
        cycle.index, cycle.start, cycle.phase = stats.cycles, start, phase
        goal = limiter.step(targets[k], speeds[k])
        link.write_goals(limiter.to_ticks(goal))
        present_ticks = link.read_present()
        bus = clock.now() - start
        present = [s.to_radians(present_ticks[s.id]) for s in servos]
        stats.add(start, deadline, phase, goal, present, bus)
        if log is not None:
            log.add(start, deadline, phase, goal, present, bus)
        k += 1
        now = clock.now()
        if k < n and now >= t0 + (k + 1) * period:  # missed a whole slot
            report.overruns += 1
            if phases[k] == MOTION:  # keep the motion on time: skip to the current slot
                nk = min(last_motion, int((now - t0) / period))
                if nk > k:
                    report.skipped_cycles += nk - k
                    k = nk
            else:  # approach and settle are paced by position, not time: never skip them
                t0 = now - k * period


def _fill_report(report: StreamReport, stats: CycleStats, limiter, link: Link) -> None:
    report.cycles = stats.cycles
    report.bytes_sent, report.bytes_received = link.bytes_sent, link.bytes_received
    report.bus_physical_min_ms = link.physical_cycle_time() * 1e3
    if limiter is not None:
        report.goals_out_of_limits = limiter.out_of_limits
        report.goals_clamped = limiter.clamped
        report.goals_speed_capped = limiter.speed_capped
    for key, value in stats.summary().items():
        setattr(report, key, value)
    report.motion_cycles = stats.phase_counts.get(MOTION, 0)
    report.approach_cycles = stats.phase_counts.get(APPROACH, 0)


def load_stream_input(path):
    """The RobotMotion to stream from ``path``: a RobotMotion ``.npz`` (RobotMotion.save) or
    a pipeline ``plan.npz`` (its robot motion), via ``humotion.pipeline.plan_file``."""
    try:
        from humotion.pipeline.plan_file import load_robot_motion
    except ImportError:
        from humotion.motion.robot_motion import RobotMotion

        return RobotMotion.load(path)
    return load_robot_motion(path)

