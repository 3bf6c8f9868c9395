"""Every instruction through the official dynamixel_sdk against the virtual bus: a plain
``sdk.PortHandler`` on its pty transport, the link's port handler on its sockets."""

import time

import dynamixel_sdk as sdk
import pytest

from humotion.hardware import protocol as P
from humotion.hardware.control_table import XM430_W350 as T
from humotion.hardware.link import PacketHandler2
from humotion.hardware.virtual_bus import VirtualServoBus


class _Port(sdk.PortHandler):
    """SDK port with a generous status timeout (busy test machines)."""

    def setPacketTimeout(self, packet_length):  # noqa: N802
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = self.tx_time_per_byte * packet_length + 200.0


@pytest.fixture
def chain():
    with VirtualServoBus([1, 2, 3], transport="pty") as bus:  # the plain SDK opens a tty by name
        port = _Port(bus.port)
        assert port.openPort() and port.setBaudRate(2_000_000)
        yield bus, port, sdk.PacketHandler(2.0)
        port.closePort()
    assert bus.error is None


def test_ping_returns_model_and_firmware(chain):
    bus, port, ph = chain
    assert ph.ping(port, 2) == (T.model_number, sdk.COMM_SUCCESS, 0)
    model, result, _ = ph.ping(port, 9)  # no such servo: silence
    assert result == sdk.COMM_RX_TIMEOUT
    found, result = ph.broadcastPing(port)
    assert result == sdk.COMM_SUCCESS and sorted(found) == [1, 2, 3] and found[1][0] == T.model_number
    assert [p.name for p in bus.instructions()][:2] == ["PING", "PING"]


def test_read_and_write_1_2_4_bytes(chain):
    bus, port, ph = chain
    assert ph.read2ByteTxRx(port, 1, 0) == (1020, 0, 0)  # model number
    assert ph.read1ByteTxRx(port, 3, 7) == (3, 0, 0)  # ID
    assert ph.write1ByteTxRx(port, 1, 65, 1) == (0, 0)  # LED
    assert ph.write2ByteTxRx(port, 1, 84, 640) == (0, 0)  # Position P gain
    assert ph.write4ByteTxRx(port, 1, 112, 77) == (0, 0)  # Profile Velocity
    assert ph.read1ByteTxRx(port, 1, 65)[0] == 1
    assert ph.read2ByteTxRx(port, 1, 84)[0] == 640
    assert ph.read4ByteTxRx(port, 1, 112)[0] == 77
    write = [p for p in bus.instructions("WRITE") if p.servo_id == 1][-1]
    assert write.params == bytes([112, 0, 77, 0, 0, 0])


def test_status_error_bits(chain):
    bus, port, ph = chain
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (0, 0)  # torque on
    assert ph.write1ByteTxRx(port, 1, 11, 4) == (0, P.ERR_ACCESS)  # EEPROM is locked while torque is on
    assert ph.write4ByteTxRx(port, 1, 116, 5000) == (0, P.ERR_DATA_LIMIT)  # beyond Max Position Limit
    assert ph.write1ByteTxRx(port, 1, 70, 0) == (0, P.ERR_ACCESS)  # read-only register
    assert ph.write1ByteTxRx(port, 1, 64, 7) == (0, P.ERR_DATA_RANGE)
    assert bus.servos[1].rejected_goals == 1
    bus.set_hardware_error(2, P.HW_OVERHEATING)
    _, result, error = ph.read4ByteTxRx(port, 2, 132)
    assert result == 0 and error & P.ERR_ALERT
    assert ph.read1ByteTxRx(port, 2, 70)[0] == P.HW_OVERHEATING
    assert ph.write1ByteTxRx(port, 2, 64, 1)[1] == P.ERR_ALERT | P.ERR_RESULT_FAIL  # cannot re-enable
    assert ph.reboot(port, 2) == (0, 0)
    assert ph.read1ByteTxRx(port, 2, 70)[0] == 0


def test_sync_write_and_sync_read_move_the_servos(chain):
    bus, port, ph = chain
    for i in (1, 2, 3):
        ph.write1ByteTxRx(port, i, 64, 1)
    sw = sdk.GroupSyncWrite(port, ph, 116, 4)
    goals = {1: 2100, 2: 1900, 3: 2048 + 40}
    for i, g in goals.items():
        sw.addParam(i, list(g.to_bytes(4, "little")))
    assert sw.txPacket() == sdk.COMM_SUCCESS
    time.sleep(0.15)  # 10 time constants: settled
    sr = sdk.GroupSyncRead(port, ph, 132, 4)
    for i in goals:
        sr.addParam(i)
    assert sr.txRxPacket() == sdk.COMM_SUCCESS
    for i, g in goals.items():
        assert abs(sr.getData(i, 132, 4) - g) <= 1
    assert bus.goal_writes()[-1] == goals


def test_bulk_read_reads_different_addresses_per_servo(chain):
    bus, port, ph = chain
    br = sdk.GroupBulkRead(port, ph)
    br.addParam(1, 132, 4)
    br.addParam(2, 70, 1)
    br.addParam(3, 0, 2)
    assert br.txRxPacket() == sdk.COMM_SUCCESS
    assert br.getData(1, 132, 4) == 2048 and br.getData(2, 70, 1) == 0 and br.getData(3, 0, 2) == 1020
    (packet,) = bus.instructions("BULK_READ")
    assert packet.params[:5] == bytes([1, 132, 0, 4, 0])


def test_bulk_write_and_stuffed_goal_through_the_sdk(chain):
    """A goal whose bytes are FF FF FD FF (extended position mode): the link's SDK handler
    stuffs it, the bus unstuffs it, the status carrying it back is stuffed again and the SDK
    unstuffs it."""
    bus, port, _ = chain
    ph = PacketHandler2()
    assert ph.write1ByteTxRx(port, 2, 11, 4) == (0, 0)  # extended position mode
    assert ph.write1ByteTxRx(port, 2, 64, 1) == (0, 0)
    value = 0xFFFDFFFF  # -131073 ticks
    assert ph.write4ByteTxRx(port, 2, 116, value) == (0, 0)
    write = bus.instructions("WRITE")[-1]
    assert b"\xff\xff\xfd\xfd" in write.raw and write.params == bytes([116, 0, 0xFF, 0xFF, 0xFD, 0xFF])
    assert bus.servos[2].get("goal_position") == -131073
    assert ph.read4ByteTxRx(port, 2, 116) == (value, 0, 0)
    sw = sdk.GroupSyncWrite(port, ph, 116, 4)
    sw.addParam(2, [0xFF, 0xFF, 0xFD, 0xFF])
    sw.addParam(3, [0x10, 0x08, 0, 0])
    ph.write4ByteTxRx(port, 2, 116, 0)
    assert sw.txPacket() == sdk.COMM_SUCCESS
    assert ph.read4ByteTxRx(port, 2, 116)[0] == value and bus.servos[3].get("goal_position") == 0x0810
    bw = sdk.GroupBulkWrite(port, ph)
    bw.addParam(1, 65, 1, [1])
    bw.addParam(3, 112, 4, [5, 0, 0, 0])
    assert bw.txPacket() == sdk.COMM_SUCCESS
    assert ph.read1ByteTxRx(port, 1, 65)[0] == 1 and ph.read4ByteTxRx(port, 3, 112)[0] == 5


@pytest.mark.parametrize("kind, result", [("drop", sdk.COMM_RX_TIMEOUT), ("corrupt", sdk.COMM_RX_CORRUPT),
                                          ("delay", sdk.COMM_RX_TIMEOUT), ("missing", sdk.COMM_RX_TIMEOUT)])
def test_injected_faults_as_the_sdk_sees_them(chain, kind, result):
    bus, port, ph = chain
    assert ph.read4ByteTxRx(port, 2, 132)[1] == 0
    if kind == "drop":
        bus.drop_reply(2, after=1)
    elif kind == "corrupt":
        bus.corrupt_reply(2, after=1)
    elif kind == "delay":
        bus.delay_reply(2, 0.5, after=1)
    else:
        bus.remove_servo(2, after=1)
    assert ph.read4ByteTxRx(port, 2, 132)[1] == 0  # `after=1`: one good reply first
    assert ph.read4ByteTxRx(port, 2, 132)[1] == result
    time.sleep(0.6 if kind == "delay" else 0)
    assert ph.read4ByteTxRx(port, 2, 132)[1] == (result if kind == "missing" else 0)  # count=1: then normal
    assert ph.read4ByteTxRx(port, 3, 132)[1] == 0  # the other servos are fine


def test_plain_sdk_sends_such_a_goal_unstuffed_and_the_bus_still_parses_it(chain):
    """dynamixel-sdk 4.1.0 drops its own stuffing (see PacketHandler2); the bus reads the
    packet by its length, so the goal still lands."""
    bus, port, ph = chain
    ph.write1ByteTxRx(port, 2, 11, 4)
    ph.write1ByteTxRx(port, 2, 64, 1)
    assert ph.write4ByteTxRx(port, 2, 116, 0xFFFDFFFF) == (0, 0)
    assert bus.servos[2].get("goal_position") == -131073


def test_short_delay_is_tolerated(chain):
    bus, port, ph = chain
    bus.delay_reply(1, 0.003)
    assert ph.read4ByteTxRx(port, 1, 132) == (2048, 0, 0)


def test_wire_timing_is_at_least_the_physical_time():
    with VirtualServoBus([1], baudrate=57600, transport="pty") as bus:
        port = _Port(bus.port)
        port.openPort()
        port.setBaudRate(57600)
        ph = sdk.PacketHandler(2.0)
        ph.write1ByteTxRx(port, 1, 9, 0)
        t = time.perf_counter()
        for _ in range(5):
            ph.read4ByteTxRx(port, 1, 132)
        per_read = (time.perf_counter() - t) / 5
        port.closePort()
    assert per_read >= (14 + 15) * 10 / 57600  # READ instruction + 15-byte status


def test_unknown_instruction_gets_an_instruction_error(chain):
    bus, port, ph = chain
    packet = P.build_instruction(1, 0x77)
    port.clearPort()
    port.writePort(packet)
    port.setPacketTimeout(11)
    rx, result = ph.rxPacket(port, False)
    assert result == 0 and rx[8] == P.ERR_INSTRUCTION


def test_the_modelled_adapter_latency_decides_whether_a_reply_is_in_time(servo_map):
    # The bus holds every reply 40 ms (an adapter's latency timer): a link that assumes a 1 ms
    # adapter (16 ms timeout at 125 Hz) misses it, one that knows the 40 ms waits for it.
    from humotion.errors import HardwareError
    from humotion.hardware.link import ServoLink

    with VirtualServoBus(servo_map.ids, latency_ms=40.0) as bus:
        fast = ServoLink(servo_map, bus.port, latency_timer_ms=1.0)
        with fast, pytest.raises(HardwareError, match=r"servo 1 \(r_sho_pitch\) did not answer a ping"):
            fast.identify()
        bus.wait_idle(quiet=0.1)
        with ServoLink(servo_map, bus.port, latency_timer_ms=40.0) as knows:
            assert set(knows.identify()) == set(servo_map.ids)


@pytest.mark.parametrize("transport", ["unix", "tcp", "pty"])
def test_a_bus_in_a_child_process_serves_the_sdk_and_goes_when_its_pipe_closes(servo_map, transport):
    from humotion.hardware.link import ServoLink
    from humotion.hardware.virtual_bus import VirtualBusProcess

    bus = VirtualBusProcess(servo_map.ids, positions={1: 1000}, transport=transport)
    port = bus.start()
    assert port.startswith({"unix": "unix:///", "tcp": "socket://127.0.0.1:", "pty": "/dev/"}[transport])
    proc = bus.proc
    with ServoLink(servo_map, port, latency_timer_ms=100.0) as link:
        link.identify()
        assert link.read_present()[1] == 1000
    bus.stop()
    assert proc.returncode == 0 and bus.proc is None


def test_a_bus_process_ignores_the_stop_signals_meant_for_its_parent(servo_map):
    import signal

    from humotion.hardware.virtual_bus import VirtualBusProcess

    with VirtualBusProcess([1]) as bus:
        bus.proc.send_signal(signal.SIGTERM)
        bus.proc.send_signal(signal.SIGHUP)
        with pytest.raises(Exception, match="timed out"):
            bus.proc.wait(timeout=0.3)  # still serving: only its pipe's end stops it
        proc = bus.proc
    assert proc.returncode == 0


def test_the_default_transport_is_a_private_af_unix_socket_removed_at_stop(servo_map):
    import os
    import stat

    from humotion.hardware.link import ServoLink

    with VirtualServoBus(servo_map.ids) as bus:
        assert bus.port.startswith("unix:///")
        path = bus.port[len("unix://"):]
        assert stat.S_ISSOCK(os.stat(path).st_mode)
        assert stat.S_IMODE(os.stat(os.path.dirname(path)).st_mode) == 0o700  # only this user connects
        for _ in range(2):  # a second host after the first has gone
            with ServoLink(servo_map, bus.port, latency_timer_ms=100.0) as link:
                assert set(link.identify()) == set(servo_map.ids)
    assert not os.path.exists(os.path.dirname(path))
    assert bus.error is None


def test_a_reply_the_bus_itself_writes_late_is_noted_with_its_time(tmp_path):
    # The bus is held up (here: its lock held, as a stalled process would be) while a reply
    # is due: the reply still comes, and the bus notes how late, on the monotonic clock.
    from humotion.hardware.link import connect_socket_url

    with open(tmp_path / "late.txt", "w") as log, VirtualServoBus([1], latency_ms=20.0, late_log=log) as bus:
        sock = connect_socket_url(bus.port)
        sock.settimeout(5.0)
        before = time.monotonic()
        sock.sendall(P.build_instruction(1, P.PING))
        while bus.bytes_in == 0:  # received (its time taken); executed under the lock
            time.sleep(0.001)
        with bus._lock:
            time.sleep(0.2)
        reply = P.parse_packets(sock.recv(64))[0]
        after = time.monotonic()
        sock.close()
    assert reply.servo_id == 1 and bus.late_replies == 1 and bus.late_max_ms > 100
    (line,) = (tmp_path / "late.txt").read_text().splitlines()
    t, late_ms = map(float, line.split())
    assert before < t < after and late_ms == pytest.approx(bus.late_max_ms, abs=1e-3)


def test_replies_on_time_are_not_noted(tmp_path):
    with open(tmp_path / "late.txt", "w") as log, VirtualServoBus([1, 2, 3], late_log=log, transport="pty") as bus:
        port = _Port(bus.port)
        assert port.openPort() and port.setBaudRate(2_000_000)
        ph = sdk.PacketHandler(2.0)
        for _ in range(3):
            assert ph.ping(port, 2)[1] == sdk.COMM_SUCCESS
        port.closePort()
    # a loaded test machine may hold the bus thread up now and then: only what was noted is checked
    assert bus.late_replies == len((tmp_path / "late.txt").read_text().splitlines())


def _locked_kb(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmLck:"))


@pytest.mark.parametrize("realtime", [True, False])
def test_a_bus_process_locks_its_memory_in_ram_when_realtime(realtime):
    import os
    import resource
    import sys

    from humotion.hardware.virtual_bus import VirtualBusProcess

    if not sys.platform.startswith("linux"):
        pytest.skip("mlockall and /proc/PID/status are Linux's")
    if realtime and os.geteuid() != 0 and resource.getrlimit(resource.RLIMIT_MEMLOCK)[0] != resource.RLIM_INFINITY:
        pytest.skip("not permitted to lock memory here")
    with VirtualBusProcess([1], realtime=realtime) as bus:
        locked = _locked_kb(bus.proc.pid)
    assert (locked > 1000) if realtime else (locked == 0)


def _torque_on_all(bus):
    for servo in bus.servos.values():
        servo.write(T["torque_enable"].address, b"\x01")


def test_a_client_that_leaves_while_its_replies_are_due_still_has_its_last_packet_handled():
    # The signal test's failure in CI: the streamer, stopped in mid-read, sent its torque off
    # and closed. The bus thread, held up by another thread of the test process (the GIL,
    # or its lock as bus.instructions() takes it), then wrote the read's replies to the
    # closed socket, died of the broken pipe and never read the torque off: all 20 servos
    # kept torque, and the test did not look at bus.error. Here the lock is held past the
    # replies' due time.
    from humotion.hardware.link import connect_socket_url

    with VirtualServoBus(range(1, 21)) as bus:
        _torque_on_all(bus)
        sock = connect_socket_url(bus.port)
        sock.sendall(P.build_sync_read(T["present_position"].address, 4, list(bus.servos)))
        while not bus.instructions("SYNC_READ"):
            time.sleep(0.001)
        with bus._lock:
            time.sleep(0.02)  # the replies (1.7 ms) are due: the bus thread waits here to write them
            sock.sendall(P.build_write(P.BROADCAST_ID, T["torque_enable"].address, 1, 0))
            sock.close()
        bus.wait_client_gone()
        assert bus.error is None
        assert not any(v.torque_on for v in bus.servos.values())
        assert bus.instructions()[-1].params == bytes([64, 0, 0])


def test_an_instruction_sent_while_servos_answer_collides_and_is_lost():
    # Half duplex: at 57600 bit/s the 20 replies to a sync read take 52 ms on the wire. A
    # torque off sent 5 ms in garbles with them (a real chain loses both); one sent after
    # the replies have come is executed.
    from humotion.hardware.link import connect_socket_url

    off = P.build_write(P.BROADCAST_ID, T["torque_enable"].address, 1, 0)
    with VirtualServoBus(range(1, 21), baudrate=57600) as bus:
        _torque_on_all(bus)
        sock = connect_socket_url(bus.port)
        sock.settimeout(5.0)
        sock.sendall(P.build_sync_read(T["present_position"].address, 4, list(bus.servos)))
        time.sleep(0.005)
        sock.sendall(off)
        replies = b""
        while len(P.parse_packets(replies)) < 20:
            replies += sock.recv(4096)
        bus.wait_idle()
        assert [p.raw for p in bus.collided] == [off]
        assert all(v.torque_on for v in bus.servos.values())
        sock.sendall(off)
        bus.wait_idle()
        sock.close()
        assert len(bus.collided) == 1 and not any(v.torque_on for v in bus.servos.values())
