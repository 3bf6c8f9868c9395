"""Dynamixel Protocol 2.0 packets, byte for byte: header, CRC-16, byte stuffing, parsing.

This is the wire format the official ``dynamixel_sdk`` speaks. The link does not use it to
talk (it goes through the SDK); the virtual servo bus uses it to understand the SDK, and the
dry run uses it to print the exact bytes that would have been sent.

Instruction packet::

    FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM... | CRC_L CRC_H

Status packet::

    FF FF FD 00 | ID | LEN_L LEN_H | 0x55 | ERR | PARAM... | CRC_L CRC_H

``LEN`` counts INST (or 0x55 + ERR), the (stuffed) parameters and the two CRC bytes. The CRC
is CRC-16/BUYPASS (polynomial 0x8005, initial value 0, no reflection) over every byte before
it, computed after stuffing. Stuffing inserts an extra ``FD`` after any ``FF FF FD`` that
appears in the instruction+parameter bytes, so a header never appears inside a packet.
"""

from __future__ import annotations

from dataclasses import dataclass, field

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_ID = 0xFC

# Instructions.
PING = 0x01
READ = 0x02
WRITE = 0x03
REG_WRITE = 0x04
ACTION = 0x05
FACTORY_RESET = 0x06
REBOOT = 0x08
CLEAR = 0x10
STATUS = 0x55
SYNC_READ = 0x82
SYNC_WRITE = 0x83
BULK_READ = 0x92
BULK_WRITE = 0x93

INSTRUCTION_NAMES = {
    PING: "PING", READ: "READ", WRITE: "WRITE", REG_WRITE: "REG_WRITE", ACTION: "ACTION",
    FACTORY_RESET: "FACTORY_RESET", REBOOT: "REBOOT", CLEAR: "CLEAR", STATUS: "STATUS",
    SYNC_READ: "SYNC_READ", SYNC_WRITE: "SYNC_WRITE", BULK_READ: "BULK_READ", BULK_WRITE: "BULK_WRITE",
}

# Status-packet error byte: bit 7 = alert (see Hardware Error Status), bits 0..6 = error number.
ERR_ALERT = 0x80
ERR_RESULT_FAIL = 0x01
ERR_INSTRUCTION = 0x02
ERR_CRC = 0x03
ERR_DATA_RANGE = 0x04
ERR_DATA_LENGTH = 0x05
ERR_DATA_LIMIT = 0x06
ERR_ACCESS = 0x07

ERROR_NAMES = {
    ERR_RESULT_FAIL: "result fail", ERR_INSTRUCTION: "instruction error", ERR_CRC: "CRC error",
    ERR_DATA_RANGE: "data range error", ERR_DATA_LENGTH: "data length error",
    ERR_DATA_LIMIT: "data limit error", ERR_ACCESS: "access error",
}

# Hardware Error Status (address 70) bits.
HW_INPUT_VOLTAGE = 0x01
HW_OVERHEATING = 0x04
HW_MOTOR_ENCODER = 0x08
HW_ELECTRICAL_SHOCK = 0x10
HW_OVERLOAD = 0x20

HARDWARE_ERROR_NAMES = {
    HW_INPUT_VOLTAGE: "input voltage error",
    HW_OVERHEATING: "overheating",
    HW_MOTOR_ENCODER: "motor encoder error",
    HW_ELECTRICAL_SHOCK: "electrical shock",
    HW_OVERLOAD: "overload",
}


class ProtocolError(ValueError):
    """A packet that cannot be built or parsed (internal to the virtual bus and dry run)."""


def _make_crc_table() -> list[int]:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return table


_CRC_TABLE = _make_crc_table()


def crc16(data: bytes | bytearray, crc: int = 0) -> int:
    """CRC-16 with polynomial 0x8005 (initial 0, MSB first), as Protocol 2.0 defines it."""
    for b in data:
        crc = ((crc << 8) ^ _CRC_TABLE[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes | bytearray) -> bytes:
    """Insert ``FD`` after every ``FF FF FD`` in ``body`` (instruction + parameters).

    The two bytes before ``body`` in a packet are LEN_L and LEN_H, never ``FF FF`` (a
    packet is at most a few hundred bytes), so scanning ``body`` alone is enough.
    """
    out = bytearray()
    for b in body:
        out.append(b)
        if b == 0xFD and len(out) >= 3 and out[-2] == 0xFF and out[-3] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes | bytearray) -> bytes:
    """Remove the ``FD`` that :func:`stuff` inserted after each ``FF FF FD``."""
    out = bytearray()
    i = 0
    n = len(body)
    while i < n:
        b = body[i]
        out.append(b)
        if b == 0xFD and len(out) >= 3 and out[-2] == 0xFF and out[-3] == 0xFF and i + 1 < n and body[i + 1] == 0xFD:
            i += 1  # skip the stuffed FD
        i += 1
    return bytes(out)


def build_packet(servo_id: int, body: bytes | bytearray) -> bytes:
    """A full packet from ``body`` = instruction (or 0x55 + error) and parameters, unstuffed."""
    if not 0 <= servo_id <= 0xFE:
        raise ProtocolError(f"servo id {servo_id} out of range 0..254")
    stuffed = stuff(body)
    length = len(stuffed) + 2
    head = HEADER + bytes((servo_id, length & 0xFF, (length >> 8) & 0xFF))
    packet = head + stuffed
    crc = crc16(packet)
    return packet + bytes((crc & 0xFF, crc >> 8))


def build_instruction(servo_id: int, instruction: int, params: bytes | bytearray = b"") -> bytes:
    return build_packet(servo_id, bytes((instruction,)) + bytes(params))


def build_status(servo_id: int, error: int = 0, params: bytes | bytearray = b"") -> bytes:
    return build_packet(servo_id, bytes((STATUS, error)) + bytes(params))


def le(value: int, size: int) -> bytes:
    """``value`` as ``size`` little-endian bytes (two's complement for negatives)."""
    return int(value & ((1 << (8 * size)) - 1)).to_bytes(size, "little")


def from_le(data: bytes | bytearray, signed: bool = False) -> int:
    return int.from_bytes(bytes(data), "little", signed=signed)


def build_sync_write(address: int, size: int, values: dict[int, int]) -> bytes:
    """SYNC_WRITE of ``size``-byte ``values`` {servo_id: value} at ``address``."""
    params = bytearray(le(address, 2) + le(size, 2))
    for sid, value in values.items():
        params.append(sid)
        params += le(value, size)
    return build_instruction(BROADCAST_ID, SYNC_WRITE, params)


def build_write(servo_id: int, address: int, size: int, value: int) -> bytes:
    return build_instruction(servo_id, WRITE, le(address, 2) + le(value, size))


def build_sync_read(address: int, size: int, ids) -> bytes:
    return build_instruction(BROADCAST_ID, SYNC_READ, le(address, 2) + le(size, 2) + bytes(ids))


@dataclass
class Packet:
    """One parsed packet.

    Attributes:
        servo_id: the ID byte (254 = broadcast).
        instruction: instruction byte (0x55 for a status packet).
        params: parameters after unstuffing (for a status packet, after the error byte).
        error: the status error byte (status packets only, else 0).
        raw: the packet exactly as it came off the wire (stuffed, with CRC).
        time: ``time.monotonic()`` when it was complete (set by the reader).
    """

    servo_id: int
    instruction: int
    params: bytes
    error: int = 0
    raw: bytes = b""
    time: float = 0.0

    @property
    def name(self) -> str:
        return INSTRUCTION_NAMES.get(self.instruction, f"0x{self.instruction:02X}")

    def __repr__(self) -> str:
        return f"Packet(id={self.servo_id}, {self.name}, params={self.params.hex(' ')})"


@dataclass
class PacketReader:
    """Incremental parser of a byte stream into packets.

    ``feed(data)`` returns the complete packets found so far. Bytes before a header are
    dropped (counted in ``skipped_bytes``); a packet with a bad CRC is dropped and counted in
    ``crc_errors`` (a real servo ignores it too).
    """

    buffer: bytearray = field(default_factory=bytearray)
    crc_errors: int = 0
    skipped_bytes: int = 0

    def feed(self, data: bytes) -> list[Packet]:
        self.buffer += data
        packets = []
        while True:
            packet = self._next()
            if packet is None:
                return packets
            packets.append(packet)

    def _next(self) -> Packet | None:
        buf = self.buffer
        while True:
            start = buf.find(HEADER[:3])
            if start < 0:
                keep = 2 if buf.endswith(b"\xff\xff") else (1 if buf.endswith(b"\xff") else 0)
                self.skipped_bytes += len(buf) - keep
                del buf[: len(buf) - keep]
                return None
            if start:
                self.skipped_bytes += start
                del buf[:start]
            if len(buf) < 7:
                return None
            if buf[3] != 0x00:  # FF FF FD FD is stuffing, not a header; also reserved byte must be 0
                self.skipped_bytes += 1
                del buf[:1]
                continue
            length = buf[5] | (buf[6] << 8)
            total = 7 + length
            if length < 3 or length > 4096:
                self.skipped_bytes += 1
                del buf[:1]
                continue
            if len(buf) < total:
                return None
            raw = bytes(buf[:total])
            if crc16(raw[:-2]) != (raw[-2] | (raw[-1] << 8)):
                self.crc_errors += 1
                del buf[:1]
                continue
            del buf[:total]
            body = unstuff(raw[7:-2])
            instruction = body[0]
            if instruction == STATUS:
                return Packet(raw[4], STATUS, bytes(body[2:]), error=body[1] if len(body) > 1 else 0, raw=raw)
            return Packet(raw[4], instruction, bytes(body[1:]), raw=raw)


def parse_packets(data: bytes) -> list[Packet]:
    """Every complete packet in ``data``."""
    return PacketReader().feed(data)


def describe_error(error: int) -> str:
    """Human words for a status error byte, e.g. ``'alert (hardware error), data limit error'``."""
    parts = []
    if error & ERR_ALERT:
        parts.append("alert (hardware error)")
    num = error & 0x7F
    if num:
        parts.append(ERROR_NAMES.get(num, f"error {num}"))
    return ", ".join(parts) or "no error"


def describe_hardware_error(status: int) -> str:
    """Human words for a Hardware Error Status byte, e.g. ``'overload (0x20)'``."""
    names = [name for bit, name in HARDWARE_ERROR_NAMES.items() if status & bit]
    return (", ".join(names) or "unknown") + f" (0x{status:02X})"
