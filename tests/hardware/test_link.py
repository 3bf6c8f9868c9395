"""ServoLink on the virtual bus: identify, configure, torque, teach-in reads, fault messages,
the safe stop."""

import signal
import threading

import pytest
from hw_helpers import LATENCY_MS

from humotion.errors import HardwareError
from humotion.hardware import protocol as P
from humotion.hardware.link import DryRunLink, ServoLink
from humotion.hardware.virtual_bus import VirtualServoBus


def test_identify_pings_every_mapped_servo(link, bus, servo_map):
    assert link.identify() == {i: 1020 for i in servo_map.ids}
    assert [p.servo_id for p in bus.instructions("PING")] == list(servo_map.ids)


def test_missing_servo_at_identify_names_it(servo_map):
    with VirtualServoBus([i for i in servo_map.ids if i != 7]) as bus:
        link = ServoLink(servo_map, bus.port, latency_timer_ms=LATENCY_MS)
        with link:
            with pytest.raises(HardwareError, match=r"servo 7 \(r_hip_yaw\) did not answer a ping"):
                link.identify()
        assert not bus.instructions("WRITE")  # nothing was written, let alone moved


def test_cannot_open_a_port_that_does_not_exist(servo_map):
    with pytest.raises(HardwareError, match="cannot open /dev/no-such-port"):
        ServoLink(servo_map, "/dev/no-such-port").open()


@pytest.mark.parametrize("port", ["unix:///no/such/bus.sock", "ftp://example/bus"])
def test_cannot_open_a_socket_port_that_is_not_there_or_of_another_scheme(servo_map, port):
    with pytest.raises(HardwareError, match="cannot open " + port.replace(".", r"\.")):
        ServoLink(servo_map, port).open()


def test_a_bus_process_gone_mid_stream_is_a_hardware_error_not_a_traceback(servo_map):
    from humotion.hardware.virtual_bus import VirtualBusProcess

    bus = VirtualBusProcess(servo_map.ids)
    with ServoLink(servo_map, bus.start(), latency_timer_ms=LATENCY_MS) as link:
        link.identify()
        bus.stop()
        with pytest.raises(HardwareError):
            for _ in range(3):  # the first write may still reach the closing socket
                link.write_goals({s.id: s.to_ticks(0.0) for s in servo_map.servos})
                link.read_present()


def test_the_link_runs_over_each_virtual_bus_transport(servo_map):
    for transport in ("unix", "tcp", "pty"):
        with VirtualServoBus(servo_map.ids, transport=transport) as bus:
            with ServoLink(servo_map, bus.port, latency_timer_ms=LATENCY_MS) as link:
                link.identify()
                link.configure()
                link.torque_on()
                goals = {s.id: s.to_ticks(0.2) for s in servo_map.servos}
                link.write_goals(goals)
                assert set(link.read_present()) == set(servo_map.ids)
                assert bus.goal_writes()[-1] == goals
                link.torque_off(broadcast=True)
                bus.wait_idle()
            assert not any(v.torque_on for v in bus.servos.values()), transport
        assert bus.error is None


def test_configure_sets_modes_and_narrows_limits_to_the_servos(link, bus, servo_map):
    bus.servos[13].write(48, P.le(2000, 4))  # r_knee: Max Position Limit 2000 ticks
    link.identify()
    link.configure()
    for s in servo_map.ids:
        v = bus.servos[s]
        assert v.get("return_delay_time") == 0 and v.get("operating_mode") == 3 and not v.torque_on
    assert link.servo_map["r_knee"].max_ticks == 2000
    assert link.servo_map["r_knee"].bounds[1] == 2000 and servo_map["r_knee"].bounds[1] > 2000
    assert len(bus.instructions("BULK_READ")) == 1


def test_hardware_error_before_start_is_reported_by_the_bulk_read(link, bus):
    bus.set_hardware_error(9, P.HW_OVERHEATING)
    link.identify()
    with pytest.raises(HardwareError, match=r"servo 9 \(r_hip_roll\) reports a hardware error: overheating"):
        link.configure()


def test_torque_goals_and_present_positions(link, bus, servo_map):
    link.identify()
    link.configure()
    link.torque_on()
    assert all(v.torque_on for v in bus.servos.values())
    goals = {s.id: s.to_ticks(0.1) for s in servo_map.servos}
    link.write_goals(goals)
    present = link.read_present()  # a round trip: the bus has handled the SYNC_WRITE before it
    assert bus.goal_writes()[-1] == goals
    assert set(present) == set(servo_map.ids)
    link.torque_off()
    assert not any(v.torque_on for v in bus.servos.values())


def test_teach_in_torque_off_then_read_poses_moved_by_hand(link, bus, servo_map):
    link.identify()
    link.configure()
    link.torque_on()
    link.torque_off()
    knee = servo_map["l_knee"]
    bus.set_present_position(knee.id, knee.to_ticks(1.2))
    bus.set_present_position(19, servo_map["head_pan"].to_ticks(-0.5))
    pose = link.read_present_radians()
    assert set(pose) == set(servo_map.joints)
    assert pose["l_knee"] == pytest.approx(1.2, abs=0.002)
    assert pose["head_pan"] == pytest.approx(-0.5, abs=0.002)
    assert pose["r_knee"] == pytest.approx(0.0, abs=0.002)


@pytest.mark.parametrize("inject, message", [
    (lambda b: b.drop_reply(5), r"servo 5 \(r_el\): no status packet to the present-position sync read \(timeout"),
    (lambda b: b.corrupt_reply(5), r"servo 5 \(r_el\): corrupt status packet .*CRC mismatch"),
    (lambda b: b.delay_reply(5, 0.5), r"servo 5 \(r_el\): no status packet .*timeout"),
    (lambda b: b.remove_servo(5), r"servo 5 \(r_el\): no status packet"),
    (lambda b: b.set_hardware_error(5, P.HW_OVERLOAD), r"servo 5 \(r_el\) reports a hardware error: overload \(0x20\)"),
])
def test_each_fault_on_a_sync_read_raises_a_clear_message(link, bus, inject, message):
    link.identify()
    link.configure()
    link.read_present()
    inject(bus)
    with pytest.raises(HardwareError, match=message):
        link.read_present()


def test_broadcast_torque_off_needs_no_reply(link, bus):
    link.identify()
    link.configure()
    link.torque_on()
    bus.remove_servo(3)
    link.torque_off(broadcast=True)
    link.ph.ping(link.port, 1)  # a round trip: the bus has handled the broadcast before it
    assert not any(v.torque_on for i, v in bus.servos.items() if i != 3)
    (off,) = [p for p in bus.instructions("WRITE") if p.servo_id == P.BROADCAST_ID]
    assert off.params == bytes([64, 0, 0])
    assert link.safe_stop("hold").action == "holding the last goal"


def test_dry_run_link_builds_the_same_bytes_the_sdk_sends(link, bus, servo_map):
    import io

    dry = DryRunLink(servo_map, out=io.StringIO())
    goals = {s.id: s.to_ticks(-0.2) for s in servo_map.servos}
    dry.write_goals(goals)
    link.write_goals(goals)
    link.read_present()
    assert dry.sent[-1] == bus.instructions("SYNC_WRITE")[-1].raw
    assert dry.read_present() == goals


def test_the_status_timeout_is_two_cycles_unless_the_adapter_needs_more(servo_map):
    from humotion.hardware.link import status_timeout_ms

    replies = 15 * 20  # bytes of a 20-servo present-position sync read: 1.5 ms at 2 Mbps
    assert status_timeout_ms(replies, 2_000_000, 1.0, 8.0) == 16.0  # 125 Hz, adapter at 1 ms
    assert status_timeout_ms(replies, 2_000_000, 16.0, 8.0) == pytest.approx(1.5 + 32 + 2)  # FTDI default
    assert servo_map.status_timeout_cycles == 2.0
    assert status_timeout_ms(replies, 2_000_000, 1.0, 8.0, cycles=4) == 32.0  # a map's status_timeout_cycles: 4
    link = ServoLink(servo_map, "/dev/null", latency_timer_ms=1.0)
    link.set_rate(1000.0)
    assert link.status_timeout_ms(replies) == pytest.approx(1.5 + 2 + 2)  # 2 x 1 ms is less than the wire needs


def test_time_the_host_did_not_run_us_is_not_held_against_the_servos(servo_map):
    # A 60 ms stall (the receive loop looks at the clock every 0.5 ms when it runs) against a
    # 16 ms timeout: the SDK's port calls it a timeout; ours does not count the stall.
    import time

    import dynamixel_sdk as sdk

    from humotion.hardware.link import _PortHandler

    ours, plain = _PortHandler("/dev/null", 1.0, 8.0), sdk.PortHandler("/dev/null")
    for port in (ours, plain):
        port.baudrate, port.tx_time_per_byte = 2_000_000, 0.005
        port.setPacketTimeout(300)
    time.sleep(0.06)
    assert plain.isPacketTimeout() and not ours.isPacketTimeout()
    end = time.monotonic() + 5.0
    while not ours.isPacketTimeout():  # listening again (looking all the time): it does expire
        assert time.monotonic() < end


@pytest.fixture
def ctrl_c_raises():
    """Python's own Ctrl-C handler for the test (whatever an earlier test left), restored after."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_the_safe_stop_waits_out_a_read_it_cut_short_then_reads_every_servo_back(servo_map, ctrl_c_raises):
    # Ctrl-C lands as the sync read goes out; at 57600 bit/s its 20 replies are on the
    # half-duplex wire for 52 ms. The stop's torque off sent at once collided with them
    # (lost on a real chain, and on the virtual one) and nothing noticed. Once in CI the read
    # ended without the interrupt (os.kill from the bus thread; not reproduced in 15 runs under
    # load): the signal now goes to the main thread itself, under Python's own handler.
    main = threading.main_thread().ident
    with VirtualServoBus(servo_map.ids, baudrate=57600) as bus, \
            ServoLink(servo_map, bus.port, baudrate=57600, latency_timer_ms=LATENCY_MS) as link:
        link.identify()
        link.configure()
        link.torque_on()
        bus.on_instruction("SYNC_READ", lambda: signal.pthread_kill(main, signal.SIGINT))
        with pytest.raises(KeyboardInterrupt):
            link.read_present()
        outcome = link.safe_stop("torque_off")
        bus.wait_idle()
        assert bus.collided == []
        assert not any(v.torque_on for v in bus.servos.values())
    assert outcome.action == "torque off (read back from all 20 servos)"
    assert outcome.torque == {i: "off" for i in servo_map.ids} and outcome.unconfirmed == []


def test_a_torque_off_lost_on_a_misframed_bus_is_sent_again_until_read_back(link, bus, servo_map):
    # Half a packet on the wire (cut off mid-write) makes the servos take the next bytes,
    # the broadcast torque off among them, as its rest. Sent once, unconfirmed, it was lost.
    link.identify()
    link.configure()
    link.torque_on()
    half = P.build_sync_write(116, 4, {i: 2048 for i in servo_map.ids})[:60]
    assert link.port.writePort(half) == 60
    outcome = link.safe_stop("torque_off")
    bus.wait_idle()
    assert not any(v.torque_on for v in bus.servos.values())
    assert outcome.unconfirmed == [] and outcome.action == "torque off (read back from all 20 servos)"
    assert len([p for p in bus.instructions("WRITE") if p.servo_id == P.BROADCAST_ID]) >= 2  # sent again


def test_a_servo_that_cannot_be_read_back_is_named_unconfirmed(link, bus, servo_map):
    link.identify()
    link.configure()
    link.torque_on()
    bus.remove_servo(7)
    outcome = link.safe_stop("torque_off")
    assert outcome.unconfirmed == [7] and outcome.torque[7].startswith("no status packet (timeout after")
    assert outcome.action.startswith("torque off; torque state unconfirmed for 1 of 20 servos: "
                                     "servo 7 (r_hip_yaw): no status packet")
    assert not any(v.torque_on for i, v in bus.servos.items() if i != 7)


def test_hold_sends_nothing_and_reads_nothing_back(link, bus):
    link.identify()
    link.configure()
    link.torque_on()
    bus.wait_idle()
    before = len(bus.instructions())
    outcome = link.safe_stop("hold")
    bus.wait_idle()
    assert outcome.action == "holding the last goal" and outcome.torque is None
    assert len(bus.instructions()) == before and all(v.torque_on for v in bus.servos.values())
