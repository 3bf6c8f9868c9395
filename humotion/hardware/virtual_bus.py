"""A virtual chain of Dynamixel servos on a pseudo-terminal, speaking Protocol 2.0 byte for byte.

The official ``dynamixel_sdk`` opens the pty's slave side like a USB serial adapter; this
emulator reads the master side, parses instruction packets (header, CRC-16, byte stuffing),
executes PING, READ, WRITE, SYNC_READ, SYNC_WRITE, BULK_READ, BULK_WRITE and REBOOT
against one :class:`~humotion.hardware.virtual_servo.VirtualServo` per ID (XM430-W350
control table, first-order speed-limited motion), and answers with status packets (error
bits, alert bit when Hardware Error Status is set).

Wire timing: replies are not sent before the bus could have carried them, i.e. after the
instruction's and the replies' bytes x 10 bits / baud plus each servo's Return Delay Time,
so the bus time a client measures is at least the physical one.

Fault injection (each counts the servo's replies: ``after`` replies pass, then ``count`` are
hit): :meth:`drop_reply`, :meth:`corrupt_reply`, :meth:`delay_reply`, :meth:`remove_servo`
(the servo stops answering for good) and :meth:`set_hardware_error` (Hardware Error Status
bits set, torque off, alert bit in every later status). Every instruction packet received is
recorded in :attr:`VirtualServoBus.packets`.

Use::

    with VirtualServoBus(ids=range(1, 21)) as bus:      # serves in a background thread
        port = bus.port                                # e.g. /dev/pts/5, for PortHandler
        ...

or from a shell: ``python -m humotion.hardware.virtual_bus --ids 1-20`` prints the port.
"""

from __future__ import annotations

import argparse
import heapq
import math
import os
import select
import sys
import threading
import time
import tty
from dataclasses import dataclass

from humotion.hardware import protocol as P
from humotion.hardware.control_table import XM430_W350, ServoModel
from humotion.hardware.timing import use_realtime_priority
from humotion.hardware.virtual_servo import VirtualServo


@dataclass
class Fault:
    """An injected fault on ``servo_id``'s replies: ``kind`` in drop, corrupt, delay,
    missing, hardware_error; ``after`` replies pass untouched, then ``count`` are hit."""

    kind: str
    servo_id: int
    after: int = 0
    count: int = 1
    seconds: float = 0.0
    bits: int = 0
    hits: int = 0


class VirtualServoBus:
    """A chain of :class:`VirtualServo` behind a pty.

    Args:
        ids: servo IDs on the chain.
        baudrate: bit/s used for the wire timing.
        wire_timing: delay replies by their physical bus time (see module docstring).
        record: keep every received instruction packet in :attr:`packets`.
        positions: optional {id: ticks} start positions (default 2048).
        realtime: serve under SCHED_FIFO where the OS allows it (it mostly sleeps in poll);
            afterwards the attribute says whether it was granted.
    """

    def __init__(self, ids=range(1, 21), *, baudrate: int = 2_000_000, wire_timing: bool = True,
                 record: bool = True, positions: dict[int, int] | None = None, model: ServoModel = XM430_W350,
                 realtime: bool = True):
        positions = positions or {}
        self.servos: dict[int, VirtualServo] = {
            int(i): VirtualServo(int(i), model, position=positions.get(int(i), model.center_tick)) for i in ids
        }
        self.baudrate = baudrate
        self.realtime = realtime
        self.wire_timing = wire_timing
        self.record = record
        self.packets: list[P.Packet] = []
        self.faults: list[Fault] = []
        self.reader = P.PacketReader()
        self.bytes_in = 0
        self.bytes_out = 0
        self._lock = threading.RLock()
        self._out: list[tuple[float, int, bytes]] = []  # heap of (due, seq, bytes)
        self._seq = 0
        self._bus_free_at = 0.0
        self._master = self._slave = None
        self._thread = None
        self._stop = threading.Event()
        self._wake_r = self._wake_w = None
        self.port: str | None = None
        self.error: BaseException | None = None

    # -- lifecycle ---------------------------------------------------------------------
    def start(self) -> str:
        """Open the pty and serve it in a daemon thread; returns the port path."""
        self._open_pty()
        self._thread = threading.Thread(target=self._serve, name="virtual-servo-bus", daemon=True)
        self._thread.start()
        return self.port

    def stop(self) -> None:
        self._stop.set()
        if self._wake_w is not None:
            try:
                os.write(self._wake_w, b"x")
            except OSError:
                pass
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._master = self._slave = self._wake_r = self._wake_w = None

    def __enter__(self) -> "VirtualServoBus":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _open_pty(self) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line editing, before any client opens it
        tty.setraw(self._master)
        os.set_blocking(self._master, False)
        self._wake_r, self._wake_w = os.pipe()
        self.port = os.ttyname(self._slave)

    def serve_forever(self) -> None:
        """Serve in the calling thread until :meth:`stop` (or a signal)."""
        if self._master is None:
            self._open_pty()
        self._serve()

    def _serve(self) -> None:
        if self.realtime:
            # A servo answers whatever else the host is doing: SCHED_FIFO where allowed
            # (root / CAP_SYS_NICE), so a loaded machine does not fake a timeout.
            self.realtime = use_realtime_priority(priority=30)
        try:
            poller = select.poll()
            poller.register(self._master, select.POLLIN)
            poller.register(self._wake_r, select.POLLIN)
            while not self._stop.is_set():
                timeout_ms = self._flush_due()
                for fd, _ in poller.poll(timeout_ms):
                    if fd == self._wake_r:
                        os.read(self._wake_r, 64)
                        continue
                    try:
                        data = os.read(self._master, 65536)
                    except (BlockingIOError, InterruptedError):
                        continue
                    except OSError:  # EIO: no client has the slave open right now
                        time.sleep(0.001)
                        continue
                    if data:
                        self._receive(data)
        except BaseException as e:  # surfaced to tests through .error
            self.error = e

    def _flush_due(self) -> int:
        """Write every reply whose time has come; returns the poll timeout in ms: until the
        next reply is due, at most 50 (the loop also checks for stop)."""
        with self._lock:
            while self._out:
                due, _, data = self._out[0]
                now = time.monotonic()
                if due > now:
                    return max(0, min(50, math.ceil((due - now) * 1000)))
                heapq.heappop(self._out)
                self._write(data)
        return 50

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._master, view)
                view = view[n:]
                self.bytes_out += n
            except BlockingIOError:
                select.select([], [self._master], [], 0.01)

    # -- instruction handling ----------------------------------------------------------
    def _receive(self, data: bytes) -> None:
        now = time.monotonic()
        self.bytes_in += len(data)
        with self._lock:
            for packet in self.reader.feed(data):
                packet.time = now
                if self.record:
                    self.packets.append(packet)
                self._execute(packet, now)

    def _byte_time(self) -> float:
        return 10.0 / self.baudrate if self.wire_timing else 0.0

    def _execute(self, packet: P.Packet, now: float) -> None:
        start = max(now, self._bus_free_at) + len(packet.raw) * self._byte_time()
        t = start
        for sid, build in self._replies(packet):
            servo = self.servos.get(sid)
            if servo is None or self._is_missing(sid):
                continue
            if not self._wants_reply(servo, packet):
                build()  # still execute
                continue
            reply = build()
            if self.wire_timing:
                t += servo.get("return_delay_time") * 2e-6 + len(reply) * self._byte_time()
            self._send(sid, reply, t)
        self._bus_free_at = t

    def _wants_reply(self, servo: VirtualServo, packet: P.Packet) -> bool:
        level = servo.get("status_return_level")
        if packet.instruction == P.PING:
            return True
        if packet.instruction in (P.READ, P.SYNC_READ, P.BULK_READ):
            return level >= 1
        return level >= 2 and packet.servo_id != P.BROADCAST_ID

    def _replies(self, packet: P.Packet):
        """(servo_id, build) pairs: ``build()`` executes the instruction for that servo and
        returns its status packet bytes."""
        inst, p, target = packet.instruction, packet.params, packet.servo_id
        targets = list(self.servos) if target == P.BROADCAST_ID else [target]

        if inst == P.PING:
            return [(sid, lambda sid=sid: self._ping(sid)) for sid in sorted(targets)]
        if inst == P.READ and len(p) == 4 and target != P.BROADCAST_ID:
            addr, length = P.from_le(p[0:2]), P.from_le(p[2:4])
            return [(target, lambda: self._read_status(target, addr, length))]
        if inst == P.WRITE and len(p) >= 3:
            addr, data = P.from_le(p[0:2]), p[2:]
            return [(sid, lambda sid=sid: self._write_status(sid, addr, data)) for sid in targets]
        if inst == P.SYNC_READ and len(p) >= 5 and target == P.BROADCAST_ID:
            addr, length = P.from_le(p[0:2]), P.from_le(p[2:4])
            return [(sid, lambda sid=sid: self._read_status(sid, addr, length)) for sid in p[4:]]
        if inst == P.SYNC_WRITE and len(p) >= 4 and target == P.BROADCAST_ID:
            addr, length = P.from_le(p[0:2]), P.from_le(p[2:4])
            body = p[4:]
            if length == 0 or len(body) % (length + 1):
                return []
            for k in range(0, len(body), length + 1):
                servo = self.servos.get(body[k])
                if servo is not None and not self._is_missing(body[k]):
                    servo.write(addr, body[k + 1: k + 1 + length])
            return []
        if inst == P.BULK_READ and len(p) % 5 == 0 and target == P.BROADCAST_ID:
            out = []
            for k in range(0, len(p), 5):
                sid, addr, length = p[k], P.from_le(p[k + 1:k + 3]), P.from_le(p[k + 3:k + 5])
                out.append((sid, lambda sid=sid, addr=addr, length=length: self._read_status(sid, addr, length)))
            return out
        if inst == P.BULK_WRITE and target == P.BROADCAST_ID:
            k = 0
            while k + 5 <= len(p):
                sid, addr, length = p[k], P.from_le(p[k + 1:k + 3]), P.from_le(p[k + 3:k + 5])
                servo = self.servos.get(sid)
                if servo is not None and not self._is_missing(sid):
                    servo.write(addr, p[k + 5:k + 5 + length])
                k += 5 + length
            return []
        if inst == P.REBOOT:
            def reboot(sid):
                self.servos[sid].reboot()
                return P.build_status(sid, self.servos[sid].status_error())
            return [(sid, lambda sid=sid: reboot(sid)) for sid in targets]
        # Unknown or malformed instruction: an addressed servo says so.
        if target == P.BROADCAST_ID:
            return []
        return [(target, lambda: P.build_status(target, self.servos[target].status_error(P.ERR_INSTRUCTION)))]

    def _ping(self, sid: int) -> bytes:
        s = self.servos[sid]
        return P.build_status(sid, s.status_error(), P.le(s.get("model_number"), 2) + P.le(s.get("firmware_version"), 1))

    def _read_status(self, sid: int, addr: int, length: int) -> bytes:
        s = self.servos[sid]
        data, err = s.read(addr, length)
        return P.build_status(sid, s.status_error(err), data)

    def _write_status(self, sid: int, addr: int, data: bytes) -> bytes:
        s = self.servos[sid]
        err = s.write(addr, data)
        return P.build_status(sid, s.status_error(err))

    # -- faults ------------------------------------------------------------------------
    def _is_missing(self, sid: int) -> bool:
        return any(f.kind == "missing" and f.servo_id == sid and f.after < 0 for f in self.faults)

    def _send(self, sid: int, reply: bytes, due: float) -> None:
        for f in self.faults:
            if f.servo_id != sid or f.count <= 0 or f.after < 0:
                continue
            if f.after > 0:
                f.after -= 1
                continue
            f.count -= 1
            f.hits += 1
            if f.kind == "drop":
                return
            if f.kind == "corrupt":
                reply = reply[:-1] + bytes((reply[-1] ^ 0x5A,))
            elif f.kind == "delay":
                due += f.seconds
            elif f.kind == "missing":
                f.after = -1  # from now on the servo is gone
                return
            elif f.kind == "hardware_error":
                self.servos[sid].set_hardware_error(f.bits)
                # this reply already carries the alert bit
                body = P.parse_packets(reply)[0]
                reply = P.build_status(sid, body.error | P.ERR_ALERT, body.params)
        heapq.heappush(self._out, (due, self._seq, reply))
        self._seq += 1

    def _add(self, fault: Fault) -> Fault:
        if fault.servo_id not in self.servos:
            raise KeyError(f"no servo {fault.servo_id} on the virtual bus")
        with self._lock:
            self.faults.append(fault)
        return fault

    def drop_reply(self, servo_id: int, *, after: int = 0, count: int = 1) -> Fault:
        """Swallow ``count`` status packets of ``servo_id`` after ``after`` good ones."""
        return self._add(Fault("drop", servo_id, after, count))

    def corrupt_reply(self, servo_id: int, *, after: int = 0, count: int = 1) -> Fault:
        """Flip bits of the CRC of ``count`` status packets (the SDK sees a CRC mismatch)."""
        return self._add(Fault("corrupt", servo_id, after, count))

    def delay_reply(self, servo_id: int, seconds: float, *, after: int = 0, count: int = 1) -> Fault:
        return self._add(Fault("delay", servo_id, after, count, seconds=seconds))

    def remove_servo(self, servo_id: int, *, after: int = 0) -> Fault:
        """The servo stops answering for good (unplugged) after ``after`` more replies;
        ``after=0`` means at once."""
        fault = Fault("missing", servo_id, after, 1)
        if after == 0:
            fault.after, fault.count, fault.hits = -1, 0, 1
        return self._add(fault)

    def set_hardware_error(self, servo_id: int, bits: int = P.HW_OVERLOAD, *, after: int = 0) -> Fault:
        """Set Hardware Error Status ``bits`` on ``servo_id`` after ``after`` more replies
        (``after=0``: now)."""
        if after == 0:
            with self._lock:
                self.servos[servo_id].set_hardware_error(bits)
            return Fault("hardware_error", servo_id, 0, 0, bits=bits, hits=1)
        return self._add(Fault("hardware_error", servo_id, after, 1, bits=bits))

    def set_present_position(self, servo_id: int, ticks: int) -> None:
        """Move ``servo_id``'s horn to ``ticks``, as a hand would while its torque is off."""
        with self._lock:
            self.servos[servo_id].set_present_position(ticks)

    def clear_faults(self) -> None:
        with self._lock:
            self.faults.clear()

    # -- inspection --------------------------------------------------------------------
    def wait_idle(self, timeout: float = 2.0, quiet: float = 0.03) -> None:
        """Wait until every byte a client wrote has been handled and no reply is pending
        (nothing new for ``quiet`` seconds); instructions that expect no reply (SYNC_WRITE,
        broadcasts) are otherwise still in flight when the client returns."""
        import fcntl
        import struct
        import termios

        end = time.monotonic() + timeout
        last, since = -1, time.monotonic()
        while time.monotonic() < end:
            try:
                pending = struct.unpack("i", fcntl.ioctl(self._master, termios.FIONREAD, b"\0\0\0\0"))[0]
            except (OSError, TypeError):
                pending = 0
            with self._lock:
                count = self.bytes_in + len(self._out)
            if pending or count != last:
                last, since = count, time.monotonic()
            elif time.monotonic() - since >= quiet:
                return
            time.sleep(0.005)

    def instructions(self, name: str | None = None) -> list[P.Packet]:
        """Recorded instruction packets, optionally only those named ``name`` (e.g. 'SYNC_WRITE')."""
        with self._lock:
            return [p for p in self.packets if name is None or p.name == name]

    def goal_writes(self) -> list[dict[int, int]]:
        """Every Goal Position the bus received, in order: one {id: ticks} per packet
        (SYNC_WRITE, WRITE or BULK_WRITE touching address 116)."""
        addr = XM430_W350["goal_position"].address
        out = []
        for p in self.instructions():
            if p.instruction == P.SYNC_WRITE and P.from_le(p.params[0:2]) == addr:
                n = P.from_le(p.params[2:4])
                body = p.params[4:]
                out.append({body[k]: P.from_le(body[k + 1:k + 5], signed=True)
                            for k in range(0, len(body), n + 1)})
            elif p.instruction == P.WRITE and P.from_le(p.params[0:2]) == addr:
                out.append({p.servo_id: P.from_le(p.params[2:6], signed=True)})
        return out


def _parse_ids(text: str) -> list[int]:
    ids = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            ids.extend(range(int(a), int(b) + 1))
        elif part:
            ids.append(int(part))
    return ids


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m humotion.hardware.virtual_bus",
                                     description="Serve a virtual Dynamixel chain on a pty; prints the port.")
    parser.add_argument("--ids", default="1-20", help="servo IDs, e.g. 1-20 or 1,2,5")
    parser.add_argument("--baud", type=int, default=2_000_000)
    parser.add_argument("--no-wire-timing", action="store_true")
    parser.add_argument("--no-realtime", action="store_true", help="do not ask for SCHED_FIFO")
    args = parser.parse_args(argv)
    bus = VirtualServoBus(_parse_ids(args.ids), baudrate=args.baud, wire_timing=not args.no_wire_timing, record=False,
                          realtime=not args.no_realtime)
    bus._open_pty()
    print(bus.port, flush=True)
    try:
        bus.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        bus.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
