"""Protocol 2.0 packets against the official SDK's own CRC and stuffing code."""

import dynamixel_sdk as sdk
from hypothesis import given, settings
from hypothesis import strategies as st

from humotion.hardware import protocol as P

PH = sdk.PacketHandler(2.0)


def test_ping_packet_matches_the_emanual_example():
    # e-Manual, Protocol 2.0, PING example for ID 1.
    assert P.build_instruction(1, P.PING).hex(" ").upper() == "FF FF FD 00 01 03 00 01 19 4E"


@given(st.binary(max_size=200))
def test_crc_equals_the_sdk_crc(data):
    assert P.crc16(data) == PH.updateCRC(0, list(data), len(data))


def _sdk_packet(servo_id, body):
    """What the SDK puts on the wire for an instruction ``body`` (its txPacket, minus the port)."""
    n = len(body) + 2
    pkt = [0xFF, 0xFF, 0xFD, 0x00, servo_id, n & 0xFF, n >> 8] + list(body) + [0, 0]
    pkt = PH.addStuffing(pkt)
    total = (pkt[5] | pkt[6] << 8) + 7
    crc = PH.updateCRC(0, pkt, total - 2)
    pkt[total - 2], pkt[total - 1] = crc & 0xFF, crc >> 8
    return bytes(pkt[:total])


@settings(max_examples=200)
@given(st.integers(0, 252), st.lists(st.sampled_from([0xFF, 0xFD, 0x00, 0x12]), min_size=1, max_size=40))
def test_build_packet_equals_the_sdk_bytes_with_stuffing(servo_id, params):
    body = bytes([P.WRITE] + params)
    assert P.build_packet(servo_id, body) == _sdk_packet(servo_id, body)


@given(st.lists(st.sampled_from([0xFF, 0xFD, 0x00, 0x01]), max_size=60).map(bytes))
def test_stuff_unstuff_round_trip_and_no_header_inside(body):
    stuffed = P.stuff(body)
    assert P.unstuff(stuffed) == body
    # after stuffing, FF FF FD is always followed by FD: never a false header
    for i in range(len(stuffed) - 2):
        if stuffed[i:i + 3] == b"\xff\xff\xfd":
            assert i + 3 < len(stuffed) and stuffed[i + 3] == 0xFD


def test_goal_with_ff_ff_fd_bytes_is_stuffed_and_parses_back():
    value = 0xFFFDFFFF  # little-endian FF FF FD FF
    packet = P.build_write(3, 116, 4, value)
    assert b"\xff\xff\xfd\xfd" in packet[7:]
    (parsed,) = P.parse_packets(packet)
    assert parsed.instruction == P.WRITE and parsed.params == bytes([116, 0, 0xFF, 0xFF, 0xFD, 0xFF])


@given(st.integers(1, 30), st.binary(max_size=8))
def test_reader_finds_packets_in_any_chunking_and_after_garbage(cut, garbage):
    garbage = garbage.replace(b"\xff", b"")
    stream = garbage + P.build_status(5, 0, b"\x01\x02") + P.build_sync_read(132, 4, [1, 2, 3])
    reader = P.PacketReader()
    got = []
    for i in range(0, len(stream), cut):
        got += reader.feed(stream[i:i + cut])
    assert [(p.servo_id, p.instruction) for p in got] == [(5, P.STATUS), (P.BROADCAST_ID, P.SYNC_READ)]
    assert got[0].params == b"\x01\x02" and got[0].error == 0


def test_reader_drops_a_packet_with_a_bad_crc():
    bad = bytearray(P.build_status(1, 0, b"\x00"))
    bad[-1] ^= 0xFF
    reader = P.PacketReader()
    assert reader.feed(bytes(bad) + P.build_status(2)) == [P.Packet(2, P.STATUS, b"", raw=P.build_status(2))]
    assert reader.crc_errors == 1


def test_error_descriptions():
    assert P.describe_error(0x80 | P.ERR_DATA_LIMIT) == "alert (hardware error), data limit error"
    assert P.describe_hardware_error(P.HW_OVERLOAD | P.HW_OVERHEATING) == "overheating, overload (0x24)"
