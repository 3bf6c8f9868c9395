"""Links to a chain of servos: the real one through ``dynamixel_sdk``, and a dry run.

A :class:`Link` speaks in servo IDs and position ticks; :mod:`humotion.hardware.stream`
does the radians, the limits and the timing. Both links share one small interface:

    open() / close()            the port (a dry run opens none)
    identify()                  ping every mapped servo, check its model, before anything moves
    configure()                 torque off, operating mode, return delay, profile, read limits
    torque_on() / torque_off()
    write_goals({id: ticks})    one SYNC_WRITE of Goal Position
    read_present() -> {id: ticks}  one SYNC_READ of Present Position; the status error byte
                                of every reply is checked, and an alert bit is followed by a
                                read of Hardware Error Status, so a servo fault surfaces in
                                the cycle it happens.
    set_rate(hz)                the control rate, which sets the status timeout
    safe_stop(on_end) -> StopOutcome  hold, or torque off confirmed servo by servo

Every communication fault raises :class:`~humotion.errors.HardwareError` with a message naming
the servo, its joint and what went wrong. The replies to a SYNC_READ / BULK_READ are taken in
whatever order they arrive and matched by ID (the SDK's ``readRx`` waits for one ID and drops
any other, so one late reply used to be blamed on the next servo). The status timeout is
:func:`status_timeout_ms`: two control periods, or what the replies' wire time and the
adapter latency need if that is more, so a missing reply is found within two cycles.

The safe stop (:meth:`ServoLink.safe_stop`) first waits out an exchange it cut short (a stop
signal or a fault in the middle of a read): the bus is half duplex, and a torque off sent
while servos are still answering collides with their replies and is lost. It then sends one
broadcast torque off and reads every servo's Torque Enable back, one by one, sending the
torque off again (broadcast and addressed) to any servo that did not confirm, up to
``STOP_ROUNDS`` rounds; the outcome names each servo whose torque state it could not confirm.
"""

from __future__ import annotations

import fcntl
import select
import socket
import struct
import sys
import termios
import time
from contextlib import contextmanager
from dataclasses import dataclass, replace

import dynamixel_sdk as sdk
from dynamixel_sdk.protocol2_packet_handler import PKT_ERROR, PKT_ID, PKT_PARAMETER0

from humotion.errors import HardwareError
from humotion.hardware import protocol as P
from humotion.hardware.control_table import OPERATING_MODES, XM430_W350
from humotion.hardware.servo_map import ServoMap

T = XM430_W350  # every supported model shares these addresses
# Rounds of (torque off, read Torque Enable back) the safe stop tries per servo before it
# reports that servo's torque state as unconfirmed.
STOP_ROUNDS = 3
STILL_ON = "still on"  # a servo's torque state read back as 1


@dataclass
class StopOutcome:
    """What a safe stop did.

    Attributes:
        action: one line for the report's ``end_action``: "holding the last goal", "torque
            off (read back from all N servos)", "torque off sent; torque state unconfirmed
            for ..." and the like.
        torque: {servo id: "off" or why it is not known to be off}, read back after a torque
            off; None where nothing was read back (hold, a dry run, no port).
    """

    action: str
    torque: dict[int, str] | None = None

    @property
    def unconfirmed(self) -> list[int]:
        """IDs whose torque was to go off and was not read back off."""
        return [i for i, state in (self.torque or {}).items() if state != "off"]


class Link:
    """Base class: the interface :func:`humotion.hardware.stream.stream_motion` drives.

    Attributes:
        servo_map: the map; :meth:`configure` may narrow its tick limits to the servos' own.
        bytes_sent, bytes_received: bus traffic so far (without stuffing).
    """

    name = "link"

    def __init__(self, servo_map: ServoMap):
        self.servo_map = servo_map
        self.bytes_sent = 0
        self.bytes_received = 0

    # -- interface -------------------------------------------------------------------
    def open(self) -> None: ...

    def close(self) -> None: ...

    def identify(self) -> dict[int, int]:
        raise NotImplementedError

    def configure(self) -> None:
        raise NotImplementedError

    def torque_on(self) -> None:
        raise NotImplementedError

    def torque_off(self) -> None:
        raise NotImplementedError

    def write_goals(self, goals: dict[int, int]) -> None:
        raise NotImplementedError

    def read_present(self) -> dict[int, int]:
        raise NotImplementedError

    def set_rate(self, rate_hz: float) -> None:
        """The control rate the link is driven at (a real link derives its timeout from it)."""

    def settle(self) -> None:
        """Before a stop: wait out an exchange that was cut short (nothing to wait for here)."""

    def confirm_torque_off(self) -> dict[int, str] | None:
        """After the broadcast torque off: {id: "off" or why not}, or None where there are no
        servos to read back (a dry run)."""
        return None

    def safe_stop(self, on_end: str, on_sent=None) -> StopOutcome:
        """End the stream: ``"hold"`` (nothing sent: every servo keeps its last goal) or
        ``"torque_off"``: :meth:`settle`, one broadcast torque off, :meth:`confirm_torque_off`.
        ``on_sent()`` is called the moment the stop is on the wire (for hold: decided).

        Returns a :class:`StopOutcome`; never raises (it runs on the error path)."""
        if not self.is_open:
            _call(on_sent)
            return StopOutcome("nothing sent (the port never opened)")
        self.settle()
        if on_end == "hold":
            _call(on_sent)
            return StopOutcome("holding the last goal")
        try:
            self.torque_off(broadcast=True)
            failed = None
        except Exception as e:  # the bus itself may be what failed
            failed = str(e)
        _call(on_sent)
        torque = self.confirm_torque_off()
        return StopOutcome(_stop_note(torque, self.servo_map, failed), torque)

    @property
    def is_open(self) -> bool:
        return True

    # -- shared helpers --------------------------------------------------------------
    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc):
        self.close()

    def read_present_radians(self) -> dict[str, float]:
        """{joint: radians} of every mapped servo, e.g. after a teach-in pose by hand."""
        ticks = self.read_present()
        return {s.joint: s.to_radians(ticks[s.id]) for s in self.servo_map.servos}

    def cycle_bytes(self) -> int:
        """Bytes one streaming cycle puts on the wire: SYNC_WRITE of 4-byte goals, SYNC_READ
        instruction and one 4-byte status reply per servo (without stuffing)."""
        n = len(self.servo_map.servos)
        return (14 + 5 * n) + (14 + n) + n * (11 + 4)

    def physical_cycle_time(self) -> float:
        """Seconds the cycle's bytes take at the baud rate: bytes x 10 bits / baud."""
        return self.cycle_bytes() * 10.0 / self.servo_map.baudrate


def _call(fn) -> None:
    if fn is not None:
        fn()


def _stop_note(torque: dict[int, str] | None, servo_map: ServoMap, failed: str | None) -> str:
    """The end action of a torque-off stop, from what was read back (None: nothing was)."""
    sent = f"torque off failed: {failed}" if failed else "torque off"
    if torque is None:
        return sent
    bad = [i for i, state in torque.items() if state != "off"]
    if not bad:
        return f"{sent} (read back from all {len(torque)} servos)"
    which = "; ".join(f"{servo_map.label(i)}: {torque[i]}" for i in bad)
    return f"{sent}; torque state unconfirmed for {len(bad)} of {len(torque)} servos: {which}"


def status_timeout_ms(reply_bytes: int, baudrate: int, latency_ms: float, period_ms: float,
                      cycles: float = 2.0) -> float:
    """How long to wait for ``reply_bytes`` of status packets, ms: ``cycles`` control periods
    (default two, so a missing reply is found within two cycles), but never less than the
    replies can take:
    their wire time (bytes x 10 / baud), twice the adapter's latency timer (it may hold the
    request and the reply) and 2 ms (the SDK's own margin). At 125 Hz with the adapter at 1 ms:
    16 ms; at the FTDI default of 16 ms the latency decides (~35.5 ms, over four cycles).
    Two periods, not one: the host's own scheduling (the tty layer moves serial bytes in a
    kernel worker of normal priority) delays a reply by several ms now and then on a loaded
    machine, and a reply that late has cost the cycle anyway."""
    return max(cycles * period_ms, reply_bytes * 10_000.0 / baudrate + 2.0 * latency_ms + 2.0)


class _PortHandler(sdk.PortHandler):
    """The SDK's PortHandler with the status timeout of :func:`status_timeout_ms`, and a
    read that waits (in ``select``, up to ``poll_s``) instead of spinning when nothing has
    arrived yet.

    The SDK waits ``bytes x byte_time + 2 x 16 ms + 2 ms`` whatever the adapter and the cycle.
    The SDK's own read returns at once and its receive loop spins on it, holding a CPU and,
    in one process with the virtual bus, the GIL; a short blocking wait frees both.

    The timeout counts only time this process was listening: the receive loop looks at the
    clock at least every ``poll_s``, so a gap over ``STALL_MS`` between two looks means the
    host did not run us (a VM paused, a preempted CPU), and the gap is not held against the
    servos. A real servo answers while the host is stalled (its reply waits in the adapter's
    buffer); the virtual one stalls with the host, and would otherwise be blamed for it.
    """

    STALL_MS = 5.0

    def __init__(self, port_name: str, latency_timer_ms: float, period_ms: float, cycles: float = 2.0,
                 poll_s: float = 0.0005):
        super().__init__(port_name)
        self.latency_timer_ms = latency_timer_ms
        self.period_ms = period_ms
        self.cycles = cycles
        self.poll_s = poll_s
        self.replies_until_ms: float | None = None  # ms: an exchange in progress may get replies until then

    def setupPort(self, cflag_baud):  # noqa: N802 (SDK name)
        """A device path as the SDK opens it; a socket URL of the virtual bus
        (``unix:///path/bus.sock`` or ``socket://127.0.0.1:PORT``) as a :class:`_SocketSerial`."""
        if "://" not in self.port_name:
            return super().setupPort(cflag_baud)
        if self.is_open:
            self.closePort()
        self.ser = _SocketSerial(connect_socket_url(self.port_name))
        self.is_open = True
        self.ser.reset_input_buffer()
        self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
        return True

    def getCurrentTime(self):  # noqa: N802 (SDK name)
        """Milliseconds on the monotonic clock (the SDK uses wall time, which NTP may step)."""
        return time.monotonic() * 1000.0

    def readPort(self, length):  # noqa: N802 (SDK name)
        data = self.ser.read(length)
        if not data and length:
            select.select([self.ser.fileno()], [], [], self.poll_s)
            data = self.ser.read(length)
        return data

    def setPacketTimeout(self, packet_length):  # noqa: N802 (SDK name)
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = status_timeout_ms(packet_length, self.baudrate, self.latency_timer_ms, self.period_ms,
                                                self.cycles)
        self.last_timeout_ms = self.packet_timeout  # the SDK zeroes packet_timeout when it expires
        self._last_look = self.packet_start_time
        self.replies_until_ms = self.packet_start_time + self.packet_timeout  # cleared when the exchange is done

    def settle(self) -> None:
        """Before a stop: wait out an exchange that was cut short (its replies may still be on
        the half-duplex bus, where a new instruction would collide with them), discarding
        what arrives, then empty the input and free the port."""
        while self.replies_until_ms is not None and self.getCurrentTime() < self.replies_until_ms:
            self.readPort(4096)  # waits up to poll_s when nothing comes
        self.replies_until_ms = None
        self.clearPort()
        self.is_using = False  # the cut-short SDK call never released it

    def isPacketTimeout(self):  # noqa: N802 (SDK name)
        now = self.getCurrentTime()
        gap = now - getattr(self, "_last_look", now)
        if gap > self.STALL_MS:
            self.packet_start_time += gap
        self._last_look = now
        return super().isPacketTimeout()


def connect_socket_url(url: str) -> socket.socket:
    """A connected stream socket for ``unix://PATH`` (AF_UNIX) or ``socket://HOST:PORT``
    (TCP, without Nagle's delay). Raises OSError (or ValueError for another scheme)."""
    scheme, _, rest = url.partition("://")
    if scheme == "unix":
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.connect(rest)
        except OSError:
            sock.close()
            raise
        return sock
    if scheme == "socket":
        host, _, port = rest.rpartition(":")
        sock = socket.create_connection((host, int(port)))
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return sock
    raise ValueError(f"unknown port URL scheme {scheme!r} (unix:// or socket://)")


class _SocketSerial:
    """What the SDK's PortHandler (and :class:`_PortHandler`) use of a pyserial ``Serial``,
    on a connected stream socket: the virtual bus's AF_UNIX or TCP transport.

    Reads never block (the SDK's ``timeout=0``); writes hand every byte to the kernel, so
    ``flush`` has nothing left to wait for. A peer that has gone reads as silence (the link
    then reports the missing status packets) and takes no bytes (the SDK reports a failed
    transmission)."""

    def __init__(self, sock: socket.socket):
        self.sock = sock
        sock.setblocking(True)

    @property
    def is_open(self) -> bool:
        return self.sock.fileno() >= 0

    def fileno(self) -> int:
        return self.sock.fileno()

    def read(self, size: int = 1) -> bytes:
        try:
            return self.sock.recv(size, socket.MSG_DONTWAIT)
        except (BlockingIOError, InterruptedError, ConnectionError):
            return b""

    def write(self, data) -> int:
        try:
            self.sock.sendall(bytes(data))
        except OSError:  # the bus has gone
            return 0
        return len(data)

    def flush(self) -> None:
        """Nothing to do: :meth:`write` returns once the kernel has every byte."""

    @property
    def in_waiting(self) -> int:
        return struct.unpack("i", fcntl.ioctl(self.sock.fileno(), termios.FIONREAD, b"\0\0\0\0"))[0]

    def reset_input_buffer(self) -> None:
        while self.read(65536):
            pass

    def close(self) -> None:
        self.sock.close()


def adapter_latency_ms(port: str) -> float | None:
    """The FTDI latency timer (ms) of a USB serial ``port`` such as /dev/ttyUSB0, if Linux
    exposes it; None otherwise (a pty, another OS)."""
    import os

    name = os.path.basename(os.path.realpath(port))
    try:
        with open(f"/sys/bus/usb-serial/devices/{name}/latency_timer") as f:
            return float(f.read().strip())
    except (OSError, ValueError):
        return None


class PacketHandler2(sdk.Protocol2PacketHandler):
    """The SDK's Protocol 2.0 packet handler with its byte stuffing made effective.

    In dynamixel-sdk 4.1.0, ``addStuffing`` builds a new list when it has to insert a byte
    and returns it, but ``txPacket`` ignores the return value, so a packet whose parameters
    contain ``FF FF FD`` goes out unstuffed. Here the stuffed bytes are written back into the
    caller's list, so ``txPacket`` sends them (with the length and CRC of the stuffed packet).
    """

    def addStuffing(self, packet):  # noqa: N802 (SDK name)
        stuffed = super().addStuffing(list(packet))
        packet[:] = stuffed
        return packet


class ServoLink(Link):
    """The real link: ``dynamixel_sdk`` Protocol 2.0 on a serial port (or the virtual bus's
    ``unix://`` socket, TCP ``socket://`` or pty).

    Args:
        servo_map: which servos, with their limits.
        port: device, e.g. ``/dev/ttyUSB0``, or a virtual bus URL (``unix:///tmp/.../bus.sock``).
        baudrate: bit/s (default: the map's).
        latency_timer_ms: USB latency for the status timeout (default: the adapter's own
            latency timer where Linux shows it, /sys/bus/usb-serial/devices/ttyUSB*/latency_timer,
            else the map's).

    The control period in the timeout is the map's rate until :meth:`set_rate`.
    """

    name = "servo"

    def __init__(self, servo_map: ServoMap, port: str, *, baudrate: int | None = None,
                 latency_timer_ms: float | None = None):
        super().__init__(servo_map)
        self.port_name = port
        self.baudrate = baudrate or servo_map.baudrate
        if latency_timer_ms is None:
            latency_timer_ms = adapter_latency_ms(port)
        self.latency_timer_ms = servo_map.latency_timer_ms if latency_timer_ms is None else latency_timer_ms
        self.period_ms = 1000.0 / servo_map.control_rate_hz
        self.port: _PortHandler | None = None
        self.ph = PacketHandler2()
        self._sync_write = None
        self._sync_read = None

    # -- port ------------------------------------------------------------------------
    def open(self) -> None:
        if self.port is not None:
            return
        port = _PortHandler(self.port_name, self.latency_timer_ms, self.period_ms, self.servo_map.status_timeout_cycles)
        try:
            ok = port.openPort() and port.setBaudRate(self.baudrate)
        except Exception as e:  # serial.SerialException, OSError
            raise HardwareError(f"cannot open {self.port_name}: {e}") from None
        if not ok:
            raise HardwareError(f"cannot open {self.port_name} at {self.baudrate} bit/s")
        self.port = port
        ids = self.servo_map.ids
        self._sync_write = sdk.GroupSyncWrite(port, self.ph, T["goal_position"].address, 4)
        for i in ids:
            self._sync_write.addParam(i, [0, 0, 0, 0])
        self._sync_read = sdk.GroupSyncRead(port, self.ph, T["present_position"].address, 4)
        for i in ids:
            self._sync_read.addParam(i)

    def close(self) -> None:
        if self.port is not None:
            try:
                self.port.closePort()
            finally:
                self.port = None

    @property
    def is_open(self) -> bool:
        return self.port is not None

    def set_rate(self, rate_hz: float) -> None:
        self.period_ms = 1000.0 / rate_hz
        if self.port is not None:
            self.port.period_ms = self.period_ms

    def status_timeout_ms(self, reply_bytes: int) -> float:
        """The timeout (ms) this link gives ``reply_bytes`` of status packets."""
        return status_timeout_ms(reply_bytes, self.baudrate, self.latency_timer_ms, self.period_ms,
                                 self.servo_map.status_timeout_cycles)

    def _require_open(self) -> _PortHandler:
        if self.port is None:
            raise HardwareError("the link is not open")
        return self.port

    @contextmanager
    def _exchange(self, reply_bytes: int):
        """One request and up to ``reply_bytes`` of replies. If the body does not finish (a
        stop signal, a fault in mid-read), the port keeps the time its replies may still come
        until, for the safe stop to wait out (:meth:`_PortHandler.settle`)."""
        port = self._require_open()
        # Noted before the request goes out: Python runs a signal's handler as the write
        # returns, so the stop can begin before the SDK has set the reply timeout.
        port.replies_until_ms = port.getCurrentTime() + self.status_timeout_ms(reply_bytes)
        yield port
        port.replies_until_ms = None

    # -- faults ------------------------------------------------------------------------
    def _comm_fault(self, servo_id: int, result: int, what: str, missing=()) -> HardwareError:
        label = self.servo_map.label(servo_id)
        if result == sdk.COMM_RX_TIMEOUT:
            timeout = getattr(self.port, "last_timeout_ms", 0.0)
            others = [self.servo_map.label(i) for i in missing if i != servo_id]
            also = f"; no reply from {', '.join(others)} either" if others else ""
            return HardwareError(f"{label}: no status packet {what} (timeout after {timeout:.1f} ms) "
                                 f"on {self.port_name}{also}")
        if result == sdk.COMM_RX_CORRUPT:
            return HardwareError(f"{label}: corrupt status packet {what} (CRC mismatch or truncated) on {self.port_name}")
        return HardwareError(f"{label}: communication failed {what}: {self.ph.getTxRxResult(result)}")

    def _check_status(self, servo_id: int, error: int, what: str) -> None:
        if error & P.ERR_ALERT:
            raise self._hardware_fault(servo_id)
        if error:
            raise HardwareError(f"{self.servo_map.label(servo_id)} refused {what}: {P.describe_error(error)}")

    def _hardware_fault(self, servo_id: int) -> HardwareError:
        """Read Hardware Error Status of a servo whose status had the alert bit."""
        with self._exchange(12) as port:
            value, result, _ = self.ph.read1ByteTxRx(port, servo_id, T["hardware_error_status"].address)
        detail = P.describe_hardware_error(value) if result == sdk.COMM_SUCCESS else "status unreadable"
        return HardwareError(f"{self.servo_map.label(servo_id)} reports a hardware error: {detail}")

    def _write(self, servo_id: int, name: str, value: int) -> None:
        reg = T[name]
        fn = {1: self.ph.write1ByteTxRx, 2: self.ph.write2ByteTxRx, 4: self.ph.write4ByteTxRx}[reg.size]
        with self._exchange(11) as port:
            result, error = fn(port, servo_id, reg.address, int(value) & ((1 << 8 * reg.size) - 1))
        self.bytes_sent += 12 + reg.size
        self.bytes_received += 11
        if result != sdk.COMM_SUCCESS:
            raise self._comm_fault(servo_id, result, f"after writing {name}")
        self._check_status(servo_id, error, f"writing {name}={value}")

    def _read(self, servo_id: int, name: str) -> int:
        reg = T[name]
        fn = {1: self.ph.read1ByteTxRx, 2: self.ph.read2ByteTxRx, 4: self.ph.read4ByteTxRx}[reg.size]
        with self._exchange(11 + reg.size) as port:
            value, result, error = fn(port, servo_id, reg.address)
        self.bytes_sent += 14
        self.bytes_received += 11 + reg.size
        if result != sdk.COMM_SUCCESS:
            raise self._comm_fault(servo_id, result, f"reading {name}")
        self._check_status(servo_id, error, f"reading {name}")
        if reg.signed and value >= 1 << (8 * reg.size - 1):
            value -= 1 << (8 * reg.size)
        return value

    # -- interface -----------------------------------------------------------------------
    def identify(self) -> dict[int, int]:
        """Ping every mapped servo and check its model number. Returns {id: model_number}."""
        found = {}
        for s in self.servo_map.servos:
            with self._exchange(14) as port:
                model_number, result, error = self.ph.ping(port, s.id)
            self.bytes_sent += 10
            self.bytes_received += 14
            if result != sdk.COMM_SUCCESS:
                raise HardwareError(
                    f"{self.servo_map.label(s.id)} did not answer a ping on {self.port_name} at "
                    f"{self.baudrate} bit/s ({self.ph.getTxRxResult(result)}); check wiring, ID and baud rate")
            if model_number != s.model.model_number:
                raise HardwareError(
                    f"{self.servo_map.label(s.id)} is model number {model_number}, the servo map says "
                    f"{s.model.name} ({s.model.model_number})")
            found[s.id] = model_number
        return found

    def check_hardware_errors(self) -> None:
        """One BULK_READ of every servo's Hardware Error Status; raises on any set bit."""
        bulk = sdk.GroupBulkRead(self._require_open(), self.ph)
        addr = T["hardware_error_status"].address
        for i in self.servo_map.ids:
            bulk.addParam(i, addr, 1)
        with self._exchange(12 * len(self.servo_map.ids)):
            bulk.txPacket()
            statuses = self._receive_statuses(self.servo_map.ids, 1, "to the hardware-error bulk read")
        for i in self.servo_map.ids:
            data, _ = statuses[i]
            if data and data[0]:
                raise HardwareError(
                    f"{self.servo_map.label(i)} reports a hardware error: {P.describe_hardware_error(data[0])}; "
                    "power-cycle or reboot it before streaming")
        self.bytes_sent += 10 + 5 * len(self.servo_map.ids)
        self.bytes_received += 12 * len(self.servo_map.ids)

    def configure(self) -> None:
        """Torque off; Operating Mode, Return Delay Time, profile; read each servo's
        Min/Max Position Limit and narrow the map's tick limits to them; then one BULK_READ
        of Hardware Error Status (after the return delay is set, so it fits the timeout)."""
        servos = []
        for s in self.servo_map.servos:
            self._write(s.id, "torque_enable", 0)
            if self._read(s.id, "operating_mode") != OPERATING_MODES[s.operating_mode]:
                self._write(s.id, "operating_mode", OPERATING_MODES[s.operating_mode])
            delay = round(s.return_delay_us / 2)
            if self._read(s.id, "return_delay_time") != delay:
                self._write(s.id, "return_delay_time", delay)
            self._write(s.id, "profile_acceleration", s.profile_acceleration)
            self._write(s.id, "profile_velocity", s.profile_velocity)
            lo = max(s.min_ticks, self._read(s.id, "min_position_limit"))
            hi = min(s.max_ticks, self._read(s.id, "max_position_limit"))
            if lo >= hi:
                raise HardwareError(f"{self.servo_map.label(s.id)}: its position limits leave no range "
                                    f"inside the servo map's [{s.min_ticks}, {s.max_ticks}]")
            servos.append(replace(s, min_ticks=lo, max_ticks=hi))
        self.servo_map = replace(self.servo_map, servos=tuple(servos))
        self.check_hardware_errors()

    def torque_on(self) -> None:
        for s in self.servo_map.servos:
            self._write(s.id, "torque_enable", 1)

    def torque_off(self, broadcast: bool = False) -> None:
        """Torque off every servo: one by one with confirmation, or one broadcast WRITE that
        needs no reply (the safe stop's first step, where a servo may be gone)."""
        port = self._require_open()
        if broadcast:
            result = self.ph.write1ByteTxOnly(port, P.BROADCAST_ID, T["torque_enable"].address, 0)
            self.bytes_sent += 13
            if result != sdk.COMM_SUCCESS:
                raise HardwareError(f"broadcast torque off failed: {self.ph.getTxRxResult(result)}")
            port.ser.flush()  # wait until it is on the wire: the port may be closed next
            return
        for s in self.servo_map.servos:
            self._write(s.id, "torque_enable", 0)

    def settle(self) -> None:
        """Wait out an exchange the stop cut short (:meth:`_PortHandler.settle`)."""
        if self.port is not None:
            try:
                self.port.settle()
            except OSError:  # a port that fails here fails the broadcast too, which says so
                pass

    def confirm_torque_off(self) -> dict[int, str]:
        """Read every servo's Torque Enable back, one by one; a servo that is not read back
        off gets the torque off again (broadcast, then addressed) and is read again, up to
        ``STOP_ROUNDS`` rounds. Returns {id: "off" or why not}."""
        state = {i: "not read" for i in self.servo_map.ids}
        for attempt in range(STOP_ROUNDS):
            pending = [i for i, s in state.items() if s != "off"]
            if not pending:
                break
            if attempt:
                self._resend_torque_off([i for i in pending if state[i] == STILL_ON])
            for i in pending:
                state[i] = self._torque_state(i)
        return state

    def _torque_state(self, servo_id: int) -> str:
        """"off", or why this servo's torque is not known to be off. The status error byte is
        not held against it: a servo with a hardware error has switched its own torque off."""
        try:
            with self._exchange(12) as port:
                value, result, _ = self.ph.read1ByteTxRx(port, servo_id, T["torque_enable"].address)
        except (OSError, HardwareError) as e:
            return f"not read back ({e})"
        self.bytes_sent += 14
        self.bytes_received += 12
        if result == sdk.COMM_RX_TIMEOUT:
            return f"no status packet (timeout after {self.port.last_timeout_ms:.1f} ms)"
        if result != sdk.COMM_SUCCESS:
            return f"not read back ({self.ph.getTxRxResult(result)})"
        return "off" if value == 0 else STILL_ON

    def _resend_torque_off(self, ids) -> None:
        """The torque off again: one broadcast, then to each of ``ids`` (servos that answered
        "still on") on its own; its status packet is not needed: the read back decides."""
        try:
            self.torque_off(broadcast=True)
            for i in ids:
                with self._exchange(11) as port:
                    self.ph.write1ByteTxRx(port, i, T["torque_enable"].address, 0)
                self.bytes_sent += 13
        except (OSError, HardwareError):  # the read back that follows says what is known
            pass

    def write_goals(self, goals: dict[int, int]) -> None:
        for i, ticks in goals.items():
            v = int(ticks) & 0xFFFFFFFF
            self._sync_write.changeParam(i, [v & 0xFF, (v >> 8) & 0xFF, (v >> 16) & 0xFF, v >> 24])
        result = self._sync_write.txPacket()
        self.bytes_sent += 14 + 5 * len(goals)
        if result != sdk.COMM_SUCCESS:
            raise HardwareError(f"SYNC_WRITE of goal positions failed: {self.ph.getTxRxResult(result)}")

    def read_present(self) -> dict[int, int]:
        ids = self.servo_map.ids
        with self._exchange(15 * len(ids)):
            result = self._sync_read.txPacket()
            self.bytes_sent += 14 + len(ids)
            if result != sdk.COMM_SUCCESS:
                raise HardwareError(f"SYNC_READ of present positions failed: {self.ph.getTxRxResult(result)}")
            statuses = self._receive_statuses(ids, 4, "to the present-position sync read")
        self.bytes_received += 15 * len(ids)
        out, alerted = {}, []
        for i in ids:
            data, error = statuses[i]
            if error & P.ERR_ALERT:
                alerted.append(i)
            else:
                self._check_status(i, error, "the present-position sync read")
            out[i] = int.from_bytes(bytes(data[:4]), "little", signed=True)
        if alerted:
            raise self._hardware_fault(alerted[0])
        return out

    def _receive_statuses(self, ids, length: int, what: str) -> dict[int, tuple[list, int]]:
        """The status packets of a SYNC_READ / BULK_READ just sent to ``ids``, taken in the
        order they arrive and matched by their ID: {id: (``length`` data bytes, error byte)}.
        A packet from an ID not awaited (a stray or a duplicate) is skipped. Raises on the
        first timeout or corrupt packet, naming the servo: the sender of a corrupt packet
        where its ID is readable, else the first awaited servo that has not answered (all
        of them in the message)."""
        port = self._require_open()
        pending = list(ids)
        out = {}
        while pending:
            packet, result = self.ph.rxPacket(port, False)
            if result == sdk.COMM_SUCCESS:
                sid = packet[PKT_ID]
                if sid in pending:
                    pending.remove(sid)
                    out[sid] = (packet[PKT_PARAMETER0 + 1: PKT_PARAMETER0 + 1 + length], packet[PKT_ERROR])
                continue
            sender = packet[PKT_ID] if result == sdk.COMM_RX_CORRUPT and len(packet) > PKT_ID else None
            raise self._comm_fault(sender if sender in pending else pending[0], result, what, missing=pending)
        return out


class DryRunLink(Link):
    """Opens no port: builds the exact Protocol 2.0 packets a :class:`ServoLink` would send,
    prints them (setup in full, streaming cycles summarised) and keeps them in ``sent``.

    Present positions read back are the last goals (an ideal servo), starting at 0 rad.
    """

    name = "dry-run"

    def __init__(self, servo_map: ServoMap, *, out=None, verbose: bool = False, show_cycles: int = 3):
        super().__init__(servo_map)
        self.out = sys.stdout if out is None else out
        self.verbose = verbose
        self.show_cycles = show_cycles
        self.sent: list[bytes] = []
        self._present = {s.id: s.to_ticks(0.0) for s in servo_map.servos}
        self._goal_packets = 0

    def _emit(self, packet: bytes, what: str, always: bool = True) -> None:
        self.sent.append(packet)
        self.bytes_sent += len(packet)
        if always or self.verbose:
            print(f"dry-run: {what:<40s} {packet.hex(' ').upper()}", file=self.out)

    def identify(self) -> dict[int, int]:
        for s in self.servo_map.servos:
            self._emit(P.build_instruction(s.id, P.PING), f"PING {self.servo_map.label(s.id)}")
        return {s.id: s.model.model_number for s in self.servo_map.servos}

    def configure(self) -> None:
        for s in self.servo_map.servos:
            for name, value in (("torque_enable", 0), ("operating_mode", OPERATING_MODES[s.operating_mode]),
                                ("return_delay_time", round(s.return_delay_us / 2)),
                                ("profile_acceleration", s.profile_acceleration),
                                ("profile_velocity", s.profile_velocity)):
                reg = T[name]
                self._emit(P.build_write(s.id, reg.address, reg.size, value), f"WRITE {name}={value} id {s.id}",
                           always=self.verbose)
        print(f"dry-run: (configured {len(self.servo_map.servos)} servos: torque off, position mode, "
              "return delay, profile)", file=self.out)
        params = b"".join(bytes((i,)) + P.le(T["hardware_error_status"].address, 2) + P.le(1, 2)
                          for i in self.servo_map.ids)
        self._emit(P.build_instruction(P.BROADCAST_ID, P.BULK_READ, params), "BULK_READ hardware error status")

    def torque_on(self) -> None:
        for s in self.servo_map.servos:
            self._emit(P.build_write(s.id, T["torque_enable"].address, 1, 1), f"WRITE torque_enable=1 id {s.id}",
                       always=self.verbose)
        print(f"dry-run: (torque on for {len(self.servo_map.servos)} servos)", file=self.out)

    def torque_off(self, broadcast: bool = False) -> None:
        ids = [P.BROADCAST_ID] if broadcast else list(self.servo_map.ids)
        for i in ids:
            self._emit(P.build_write(i, T["torque_enable"].address, 1, 0), f"WRITE torque_enable=0 id {i}")

    def write_goals(self, goals: dict[int, int]) -> None:
        packet = P.build_sync_write(T["goal_position"].address, 4, goals)
        self._goal_packets += 1
        show = self._goal_packets <= self.show_cycles
        if self._goal_packets == self.show_cycles + 1 and not self.verbose:
            print("dry-run: ... (one SYNC_WRITE + SYNC_READ per cycle; --verbose prints all)", file=self.out)
        self._emit(packet, f"SYNC_WRITE goal_position #{self._goal_packets}", always=show)
        self._present.update(goals)

    def read_present(self) -> dict[int, int]:
        packet = P.build_sync_read(T["present_position"].address, 4, self.servo_map.ids)
        self.sent.append(packet)
        self.bytes_sent += len(packet)
        return dict(self._present)

