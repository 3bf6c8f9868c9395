"""stream_motion end to end through the SDK and the virtual bus: limits, speed cap, faults,
safe stop, Ctrl-C, hold, dry run, logs, degraded runs, garbage collector."""

import gc
import io
import os
import signal

import numpy as np
import pytest
from hw_helpers import LATENCY_MS, make_motion, when_streaming

from humotion.errors import HardwareError, InputError
from humotion.hardware import protocol as P
from humotion.hardware.link import DryRunLink, ServoLink
from humotion.hardware.servo_map import default_servo_map_path
from humotion.hardware.stream import sample_targets, stream_motion
from humotion.hardware.timing import SimulatedClock
from humotion.hardware.virtual_bus import VirtualServoBus
from humotion.motion.robot_motion import RobotMotion

RATE = 125.0
HUMO20_XML = default_servo_map_path().with_name("humo20.xml")


def start_at_first_frame(servo_map, motion):
    first = sample_targets(motion, servo_map, RATE)[0][0]
    return {s.id: s.to_ticks(q) for s, q in zip(servo_map.servos, first)}


def run_on_bus(servo_map, motion, bus, **kw):
    """Stream through the SDK to ``bus``; timing on a shared test machine is not what these
    tests check, so a degraded run is accepted (``report.ok``) unless a test says otherwise."""
    link = ServoLink(servo_map, bus.port, latency_timer_ms=LATENCY_MS)
    kw.setdefault("accept_degraded", True)
    try:
        return stream_motion(motion, link, servo_map=servo_map, rate_hz=RATE, settle_s=0.05, **kw)
    finally:
        link.close()


def after_fault_instructions(bus):
    """Instructions the bus got after the last SYNC_READ (the one that met the fault)."""
    bus.wait_idle()
    packets = bus.instructions()
    last_read = max(i for i, p in enumerate(packets) if p.name == "SYNC_READ")
    return packets[last_read + 1:]


def split_at_torque_off(packets):
    """(before, after) the first broadcast torque off in ``packets``; raises if there is none."""
    k = next(i for i, p in enumerate(packets) if p.servo_id == P.BROADCAST_ID and p.params == bytes([64, 0, 0]))
    return packets[:k], packets[k + 1:]


def is_torque_off_check(packet) -> bool:
    """A read of Torque Enable, or a torque off (broadcast or addressed): the stop's read back."""
    return packet.params in (bytes([64, 0, 1, 0]), bytes([64, 0, 0]))


def test_long_stream_never_leaves_the_limits_nor_exceeds_the_speed_cap(servo_map):
    # Swings far beyond the limits (amplitude 1.6 x half range) and faster than the cap.
    motion = make_motion(servo_map, seconds=2.5, amplitude=1.6, freq=1.5, seed=1)
    with VirtualServoBus(servo_map.ids, positions=start_at_first_frame(servo_map, motion)) as bus:
        report = run_on_bus(servo_map, motion, bus, on_end="torque_off")
        bus.wait_idle()
        goals = bus.goal_writes()
        torque = [v.torque_on for v in bus.servos.values()]
    assert report.stopped_reason in ("completed", "degraded") and report.ok
    assert report.goals_out_of_limits == 0 and report.goals_clamped > 0 and report.goals_speed_capped > 0
    assert report.cycles + 1 == len(goals)  # one goal write before torque on, one per cycle
    assert report.motion_cycles + report.skipped_cycles >= 2.5 * RATE
    ticks = np.array([[g[s.id] for s in servo_map.servos] for g in goals])
    bounds = np.array([s.bounds for s in servo_map.servos])
    assert (ticks >= bounds[:, 0]).all() and (ticks <= bounds[:, 1]).all()
    cap = np.array([s.max_speed / RATE / s.model.rad_per_tick for s in servo_map.servos])
    assert (np.abs(np.diff(ticks, axis=0)) <= np.ceil(cap) + 1).all()
    assert not any(torque)  # on_end torque_off
    start = start_at_first_frame(servo_map, motion)
    assert goals[0] == {i: start[i] for i in goals[0]}  # before torque on: goal = where the horn is
    assert report.max_tracking_error_rad > 0 and report.max_tracking_error_joint in servo_map.joints


def test_approach_moves_slowly_from_where_the_servos_are(servo_map):
    motion = make_motion(servo_map, seconds=0.2, amplitude=0.0)  # holds the middle of every range
    with VirtualServoBus(servo_map.ids) as bus:  # all at 0 rad
        report = run_on_bus(servo_map, motion, bus)
        bus.wait_idle()
        goals = bus.goal_writes()
    ticks = np.array([[g[s.id] for s in servo_map.servos] for g in goals])
    step = servo_map.approach_speed / RATE / servo_map.servos[0].model.rad_per_tick
    n = report.approach_cycles
    assert n > 10 and (np.abs(np.diff(ticks[: n + 1], axis=0)) <= np.ceil(step) + 1).all()
    assert (np.abs(ticks[0] - 2048) <= np.ceil(step) + 1).all()


FAULTS = {
    "drop": (lambda bus, after: bus.drop_reply(11, after=after), r"servo 11 \(r_hip_pitch\): no status packet"),
    "corrupt": (lambda bus, after: bus.corrupt_reply(11, after=after), r"servo 11 \(r_hip_pitch\): corrupt status"),
    "delay": (lambda bus, after: bus.delay_reply(11, 0.3, after=after), r"servo 11 \(r_hip_pitch\): no status packet"),
    "missing": (lambda bus, after: bus.remove_servo(11, after=after), r"servo 11 \(r_hip_pitch\): no status packet"),
    "hardware_error": (lambda bus, after: bus.set_hardware_error(11, P.HW_OVERLOAD, after=after),
                       r"servo 11 \(r_hip_pitch\) reports a hardware error: overload"),
}


@pytest.mark.parametrize("kind", list(FAULTS))
def test_each_fault_stops_safely_within_one_cycle(servo_map, kind):
    motion = make_motion(servo_map, seconds=1.0, amplitude=0.3, seed=2)
    inject, message = FAULTS[kind]
    with VirtualServoBus(servo_map.ids, positions=start_at_first_frame(servo_map, motion)) as bus:
        inject(bus, 12 + 40)  # 12 setup replies per servo, then about 40 cycles
        with pytest.raises(HardwareError, match=message) as e:
            run_on_bus(servo_map, motion, bus, on_end="torque_off")
        after = after_fault_instructions(bus)
        torque = [v.torque_on for v in bus.servos.values()]
    report = e.value.report
    assert report.stopped_reason == "fault" and "servo 11" in report.fault
    assert 30 < report.fault_cycle < 60 and report.cycles == report.fault_cycle
    assert report.fault_phase == "motion"
    # Nothing moved after the fault: no goal; the next instruction is the safe stop
    # (a hardware error is read out first, so the message can name it), then only its read back.
    assert not [p for p in after if p.name in ("SYNC_WRITE", "BULK_WRITE")]
    before, read_back = split_at_torque_off(after)
    assert [(p.name, p.servo_id) for p in before] == ([("READ", 11)] if kind == "hardware_error" else [])
    assert all(is_torque_off_check(p) for p in read_back)
    assert {p.servo_id for p in read_back if p.name == "READ"} == set(servo_map.ids)
    assert not any(t for i, t in enumerate(torque, start=1) if i != 11 or kind != "missing")
    lost = ["r_hip_pitch"] if kind == "missing" else []
    assert [j for j, state in report.torque_state.items() if state != "off"] == lost
    if lost:
        assert report.end_action.startswith("torque off; torque state unconfirmed for 1 of 20 servos: "
                                            "servo 11 (r_hip_pitch): no status packet")
    else:
        assert report.end_action == "torque off (read back from all 20 servos)"
    assert 0 < report.fault_to_stop_ms < 2000


def test_hold_keeps_torque_on_at_the_end(servo_map):
    motion = make_motion(servo_map, seconds=0.3)
    assert servo_map.on_end == "hold"  # the bundled default: a standing robot keeps its pose
    with VirtualServoBus(servo_map.ids, positions=start_at_first_frame(servo_map, motion)) as bus:
        report = run_on_bus(servo_map, motion, bus)
        bus.wait_idle()
        assert all(v.torque_on for v in bus.servos.values())
        assert not [p for p in bus.instructions("WRITE") if p.servo_id == P.BROADCAST_ID]
    assert report.end_action == "holding the last goal"


def test_a_fault_holds_the_last_goal_by_default(servo_map):
    motion = make_motion(servo_map, seconds=1.0, seed=2)
    with VirtualServoBus(servo_map.ids, positions=start_at_first_frame(servo_map, motion)) as bus:
        bus.drop_reply(11, after=12 + 40)
        with pytest.raises(HardwareError, match=r"servo 11 \(r_hip_pitch\): no status packet"):
            run_on_bus(servo_map, motion, bus)
        after = after_fault_instructions(bus)
        goals = bus.goal_writes()
        held = {i: v.get("goal_position") for i, v in bus.servos.items()}
        assert all(v.torque_on for v in bus.servos.values())
    assert after == []  # nothing at all after the faulted read: every servo keeps its last goal
    assert held == goals[-1]


def test_a_fault_before_streaming_has_no_cycle(servo_map):
    motion = make_motion(servo_map, seconds=0.3)
    with VirtualServoBus([i for i in servo_map.ids if i != 7]) as bus:
        with pytest.raises(HardwareError, match=r"servo 7 \(r_hip_yaw\) did not answer a ping") as e:
            run_on_bus(servo_map, motion, bus)
    report = e.value.report
    assert report.fault_cycle is None and report.fault_phase == "before streaming" and report.cycles == 0


def test_a_late_reply_is_waited_for_and_not_blamed_on_the_next_servo(servo_map):
    # 50 ms on servo 11, inside the status timeout: 12..20 answer first. The SDK's readRx
    # waited for 11 and dropped 12's reply, then timed out on 12 and blamed it.
    motion = make_motion(servo_map, seconds=0.5, seed=3)
    with VirtualServoBus(servo_map.ids, positions=start_at_first_frame(servo_map, motion)) as bus:
        fault = bus.delay_reply(11, 0.05, after=12 + 20)
        report = run_on_bus(servo_map, motion, bus)
    assert fault.hits == 1 and report.ok and report.fault is None


def test_a_missing_reply_names_the_servo_even_when_later_ones_arrive(servo_map):
    motion = make_motion(servo_map, seconds=0.5, seed=3)
    with VirtualServoBus(servo_map.ids, positions=start_at_first_frame(servo_map, motion)) as bus:
        bus.drop_reply(11, after=12 + 20)
        bus.drop_reply(15, after=12 + 20)
        with pytest.raises(HardwareError) as e:
            run_on_bus(servo_map, motion, bus)
    message = str(e.value)
    assert message.startswith("servo 11 (r_hip_pitch): no status packet") and "servo 15 (r_ank_pitch)" in message
    assert "servo 12" not in message


class RecordingDryRun(DryRunLink):
    """A dry-run link that notes the garbage collector's state each cycle."""

    def __init__(self, servo_map):
        super().__init__(servo_map, out=io.StringIO())
        self.gc_states = []

    def write_goals(self, goals):
        self.gc_states.append((gc.isenabled(), gc.get_freeze_count()))
        super().write_goals(goals)


def test_the_cyclic_garbage_collector_is_off_during_the_stream_and_back_after(servo_map):
    link = RecordingDryRun(servo_map)
    assert gc.isenabled()
    stream_motion(make_motion(servo_map, seconds=0.3), link, rate_hz=RATE)
    assert link.gc_states and all(not enabled and frozen > 0 for enabled, frozen in link.gc_states)
    assert gc.isenabled() and gc.get_freeze_count() == 0


class SlowHost(SimulatedClock):
    """A simulated clock on a host that spends ``cost`` seconds each time it reads the clock:
    each streaming cycle then takes 3 x cost."""

    def __init__(self, cost):
        super().__init__()
        self.cost = cost

    def now(self):
        self.t += self.cost
        return self.t


def test_a_run_that_keeps_neither_rate_nor_slots_is_degraded_not_completed(servo_map):
    motion = make_motion(servo_map, seconds=1.0, amplitude=0.0)
    slow = stream_motion(motion, DryRunLink(servo_map, out=io.StringIO()), rate_hz=RATE, clock=SlowHost(0.004))
    assert slow.stopped_reason == "degraded" and not slow.ok and slow.skipped_cycles > 0
    assert "below 95 % of the asked 125 Hz" in slow.degraded_reason and "motion cycles" in slow.degraded_reason
    accepted = stream_motion(motion, DryRunLink(servo_map, out=io.StringIO()), rate_hz=RATE, clock=SlowHost(0.004),
                             accept_degraded=True)
    assert accepted.stopped_reason == "degraded" and accepted.degraded_accepted and accepted.ok
    fine = stream_motion(motion, DryRunLink(servo_map, out=io.StringIO()), rate_hz=RATE, clock=SlowHost(0.0005))
    assert fine.stopped_reason == "completed" and fine.degraded_reason is None and fine.skipped_cycles == 0


def test_ctrl_c_stops_safely_and_reraises(servo_map):
    motion = make_motion(servo_map, seconds=3.0)
    with VirtualServoBus(servo_map.ids, positions=start_at_first_frame(servo_map, motion)) as bus:
        thread = when_streaming(bus, lambda: os.kill(os.getpid(), signal.SIGINT), goals=60)
        with pytest.raises(KeyboardInterrupt) as e:
            run_on_bus(servo_map, motion, bus, on_end="torque_off")
        thread.join()
        bus.wait_idle()
        assert not any(v.torque_on for v in bus.servos.values())
        _, read_back = split_at_torque_off(bus.instructions())
        assert read_back and all(is_torque_off_check(p) for p in read_back)
    report = e.value.report
    assert report.stopped_reason == "interrupted" and 0 < report.cycles < 3.0 * RATE
    assert report.stop_signal == "SIGINT" and report.end_action == "torque off (read back from all 20 servos)"


def test_a_torque_off_that_cannot_be_read_back_makes_a_finished_run_a_fault(servo_map):
    # Servo 11 goes silent as the end's broadcast torque off reaches it: the motion was
    # streamed, but nothing says that servo let go. Before, the run was "completed", exit 0,
    # "torque off".
    motion = make_motion(servo_map, seconds=0.3)
    with VirtualServoBus(servo_map.ids, positions=start_at_first_frame(servo_map, motion)) as bus:
        bus.on_instruction("WRITE", lambda: bus.remove_servo(11), servo_id=P.BROADCAST_ID)
        with pytest.raises(HardwareError, match=r"torque state unconfirmed .*servo 11 \(r_hip_pitch\): "
                                                r"no status packet") as e:
            run_on_bus(servo_map, motion, bus, on_end="torque_off")
    report = e.value.report
    assert report.stopped_reason == "fault" and report.fault_phase == "after streaming" and not report.ok
    assert report.fault_cycle is None and report.motion_cycles > 0
    assert report.torque_state["r_hip_pitch"].startswith("no status packet")
    assert [j for j, state in report.torque_state.items() if state != "off"] == ["r_hip_pitch"]


def test_refuses_to_start_from_a_pose_outside_the_limits(servo_map):
    motion = make_motion(servo_map, seconds=0.2)
    knee = servo_map["l_knee"]
    with VirtualServoBus(servo_map.ids, positions={knee.id: knee.to_ticks(0.0) - 400}) as bus:
        with pytest.raises(HardwareError, match=r"refusing to start: .*l_knee \(servo 14\)"):
            run_on_bus(servo_map, motion, bus)
        bus.wait_idle()
        assert not bus.goal_writes()
        assert not [p for p in bus.instructions("WRITE") if p.params[:3] == bytes([64, 0, 1])]


def test_dry_run_prints_the_packets_and_needs_no_port(servo_map):
    motion = make_motion(servo_map, seconds=0.5, amplitude=1.5, free_joint=True)
    out = io.StringIO()
    dry = DryRunLink(servo_map, out=out, show_cycles=2)
    report = stream_motion(motion, dry, rate_hz=RATE, on_end="torque_off")
    text = out.getvalue()
    assert report.stopped_reason == "completed" and report.bytes_received == 0
    assert "PING servo 20 (head_tilt)" in text and "SYNC_WRITE goal_position #2" in text
    assert "SYNC_WRITE goal_position #3" not in text and "torque_enable=0 id 254" in text
    writes = [P.parse_packets(b)[0] for b in dry.sent]
    goals = [w for w in writes if w.instruction == P.SYNC_WRITE]
    assert len(goals) == report.cycles + 1  # goal = present before torque on, then one per cycle
    for g in goals:
        body = g.params[4:]
        for k in range(0, len(body), 5):
            lo, hi = servo_map.by_id(body[k]).bounds
            assert lo <= P.from_le(body[k + 1:k + 5], signed=True) <= hi


@pytest.mark.skipif(not HUMO20_XML.exists(), reason="humo20.xml not in the repo yet")
def test_mjcf_ranges_clamp_the_goals(servo_map):
    from humotion.hardware.servo_map import mjcf_joint_ranges

    motion = make_motion(servo_map, seconds=0.5, amplitude=2.0)
    dry = DryRunLink(servo_map, out=io.StringIO())
    stream_motion(motion, dry, servo_map=servo_map, mjcf=HUMO20_XML)
    ranges = mjcf_joint_ranges(str(HUMO20_XML))
    for pkt in (P.parse_packets(b)[0] for b in dry.sent):
        if pkt.instruction != P.SYNC_WRITE:
            continue
        body = pkt.params[4:]
        for k in range(0, len(body), 5):
            s = servo_map.by_id(body[k])
            q = s.to_radians(P.from_le(body[k + 1:k + 5], signed=True))
            lo, hi = ranges[s.joint]
            assert lo - 1e-9 <= q <= hi + 1e-9


def test_a_motion_on_the_robot_models_ranges_is_streamed_unclamped(servo_map):
    # Every joint sweeps its whole MJCF range, ends included (as a checked plan may).
    from humotion.hardware.servo_map import mjcf_joint_ranges

    ranges = mjcf_joint_ranges(str(HUMO20_XML))
    s = np.linspace(0.0, 1.0, 31)
    q = np.stack([ranges[j][0] + s * (ranges[j][1] - ranges[j][0]) for j in servo_map.joints], axis=1)
    motion = RobotMotion(qpos=q, fps=10.0, joint_names=servo_map.joints, robot="humo20", has_free_joint=False)
    report = stream_motion(motion, DryRunLink(servo_map, out=io.StringIO()), rate_hz=RATE, max_speed=100.0)
    assert report.ok and report.targets_outside_limits == 0 and report.goals_clamped == 0
    beyond = RobotMotion(qpos=q * 1.1, fps=10.0, joint_names=servo_map.joints, robot="humo20", has_free_joint=False)
    clamped = stream_motion(beyond, DryRunLink(servo_map, out=io.StringIO()), rate_hz=RATE, max_speed=100.0)
    assert clamped.goals_clamped > 0 and clamped.targets_outside_limits > 0 and clamped.targets_outside_worst


def test_sample_targets_interpolates_at_the_control_rate(servo_map):
    motion = make_motion(servo_map, seconds=1.0, fps=10.0)
    targets, unmapped = sample_targets(motion, servo_map, 40.0)
    assert motion.num_frames == 11 and unmapped == []
    assert targets.shape == (44, 20)  # covers the duration 11 / 10 s at 40 Hz
    angles = motion.joint_angles
    np.testing.assert_allclose(targets[:41:4], angles, atol=1e-12)  # every 4th sample is a frame
    np.testing.assert_allclose(targets[2], (angles[0] + angles[1]) / 2, atol=1e-12)
    np.testing.assert_allclose(targets[40:], np.repeat(angles[-1:], 4, axis=0), atol=1e-12)  # last frame held
    slow, _ = sample_targets(motion, servo_map, 3.0)  # slower than the frames: still ends on the last one
    np.testing.assert_allclose(slow[-1], angles[-1], atol=1e-12)


def test_motion_must_cover_the_servo_map(servo_map):
    q = np.zeros((5, 21))
    names = list(servo_map.joints[:-1]) + ["l_wrist", "r_wrist"]
    motion = RobotMotion(qpos=q, fps=30, joint_names=names, has_free_joint=False)
    with pytest.raises(InputError, match="no joint 'head_tilt'") as e:
        sample_targets(motion, servo_map, RATE)
    assert e.value.field == "head_tilt"
    extra = RobotMotion(qpos=np.zeros((5, 21)), fps=30, joint_names=list(servo_map.joints) + ["jaw"],
                        has_free_joint=False)
    assert sample_targets(extra, servo_map, RATE)[1] == ["jaw"]


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_log_records_goal_and_present_per_cycle(servo_map, tmp_path, suffix):
    motion = make_motion(servo_map, seconds=0.3)
    path = tmp_path / f"log{suffix}"
    report = stream_motion(motion, DryRunLink(servo_map, out=io.StringIO()), log_path=path, rate_hz=RATE)
    if suffix == ".npz":
        with np.load(path) as z:
            assert z["goal"].shape == (report.cycles, 20) and z["present"].shape == (report.cycles, 20)
    else:
        lines = path.read_text().splitlines()
        assert len(lines) == report.cycles + 1 and lines[0].startswith("t_s,phase,bus_ms,goal_r_sho_pitch")
