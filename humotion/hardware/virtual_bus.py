"""A virtual chain of Dynamixel servos on a local socket or a pseudo-terminal, speaking Protocol 2.0
byte for byte.

The official ``dynamixel_sdk`` talks to it through the link's port handler: on an AF_UNIX
socket (the default, ``unix:///tmp/humotion-bus-*/bus.sock``), a loopback TCP socket, or a
pty whose slave side it opens like a USB serial adapter. This emulator reads its end, parses instruction packets (header, CRC-16, byte stuffing),
executes PING, READ, WRITE, SYNC_READ, SYNC_WRITE, BULK_READ, BULK_WRITE and REBOOT
against one :class:`~humotion.hardware.virtual_servo.VirtualServo` per ID (XM430-W350
control table, first-order speed-limited motion), and answers with status packets (error
bits, alert bit when Hardware Error Status is set).

Wire timing: replies are not sent before the bus could have carried them, i.e. after the
instruction's and the replies' bytes x 10 bits / baud plus each servo's Return Delay Time,
so the bus time a client measures is at least the physical one. The bus is half duplex, as
a real Dynamixel chain is: an instruction that reaches it while servos are still sending
status packets collides with them and is lost (not executed; recorded in
:attr:`VirtualServoBus.collided`), as a torque off sent by a host that gave up on a read would
be on a real chain. ``latency_ms`` models the USB adapter: an FTDI chip holds received bytes
until its latency timer runs out, and hands them over in USB packets, so the replies to one
instruction reach the host together, that much after the last one was on the wire (a reply an
injected fault delays comes on its own).

Fault injection (each counts the servo's replies: ``after`` replies pass, then ``count`` are
hit): :meth:`drop_reply`, :meth:`corrupt_reply`, :meth:`delay_reply`, :meth:`remove_servo`
(the servo stops answering for good) and :meth:`set_hardware_error` (Hardware Error Status
bits set, torque off, alert bit in every later status). Every instruction packet received is
recorded in :attr:`VirtualServoBus.packets`; :meth:`VirtualServoBus.on_instruction` runs an
action the moment a given instruction arrives (a test's stop signal in mid-read).

Use::

    with VirtualServoBus(ids=range(1, 21)) as bus:      # serves in a background thread
        port = bus.port                                # e.g. unix:///tmp/humotion-bus-x/bus.sock
        ...

or from a shell: ``python -m humotion.hardware.virtual_bus --ids 1-20`` prints the port.
:class:`VirtualBusProcess` runs that in a child process, as real servos are outside ours: its
replies do not wait for our GIL, our garbage collector or our scheduling.
"""

from __future__ import annotations

import argparse
import heapq
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import tty
from dataclasses import dataclass

from humotion.hardware import protocol as P
from humotion.hardware.control_table import XM430_W350, ServoModel
from humotion.hardware.timing import lock_memory, no_gc_pauses, pin_to_cpus, use_realtime_priority

TRANSPORTS = ("unix", "tcp", "pty")
BUS_PRIORITY = 45  # SCHED_FIFO priority of the serving thread; the streaming loop runs at 40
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
    """A chain of :class:`VirtualServo` behind an AF_UNIX socket (or a loopback TCP socket, or a pty).

    Args:
        ids: servo IDs on the chain.
        baudrate: bit/s used for the wire timing.
        wire_timing: delay replies by their physical bus time (see module docstring).
        record: keep every received instruction packet in :attr:`packets` (and those lost
            in a collision in :attr:`collided`).
        positions: optional {id: ticks} start positions (default 2048).
        latency_ms: the USB adapter's latency timer: every reply reaches the host this much
            after its last byte was on the wire (a U2D2 set to 1 ms, as the OP3 runs it: 1.0).
        realtime: serve under SCHED_FIFO (``BUS_PRIORITY``) where the OS allows it (it mostly
            sleeps in select); afterwards the attribute says whether it was granted.
        transport: ``"unix"`` (default; ``port`` is ``unix://PATH``, an AF_UNIX stream socket
            in a private temporary folder), ``"tcp"`` (``socket://127.0.0.1:N``) or ``"pty"``
            (``port`` is a device path, e.g. /dev/pts/5: a real tty, as a USB adapter is, which
            a plain ``dynamixel_sdk.PortHandler`` can open too). A tty moves bytes through a
            kernel worker of normal priority and loopback TCP through the network softirq,
            which under load can fall to a kernel thread of normal priority; an AF_UNIX write
            wakes the reader directly (benchmarks/virtual_bus_latency.py measures all three).
            The socket transports are opened by :class:`~humotion.hardware.link.ServoLink`.
        late_log: a text file to note each reply written over ``LATE_MS`` after it was due
            (``monotonic_s late_ms`` a line: the bus itself was held up, not a servo); the count
            and the worst are in :attr:`late_replies` and :attr:`late_max_ms` either way.
    """

    LATE_MS = 2.0

    def __init__(self, ids=range(1, 21), *, baudrate: int = 2_000_000, wire_timing: bool = True,
                 record: bool = True, positions: dict[int, int] | None = None, model: ServoModel = XM430_W350,
                 realtime: bool = True, latency_ms: float = 0.0, transport: str = "unix", late_log=None):
        if transport not in TRANSPORTS:
            raise ValueError(f"transport must be one of {', '.join(TRANSPORTS)}, got {transport!r}")
        self.transport = transport
        positions = positions or {}
        self.servos: dict[int, VirtualServo] = {
            int(i): VirtualServo(int(i), model, position=positions.get(int(i), model.center_tick)) for i in ids
        }
        self.baudrate = baudrate
        self.latency_s = latency_ms / 1000.0
        self.realtime = realtime
        self.wire_timing = wire_timing
        self.record = record
        self.packets: list[P.Packet] = []
        self.faults: list[Fault] = []
        self.reader = P.PacketReader()
        self.bytes_in = 0
        self.bytes_out = 0
        self.late_log = late_log
        self.late_replies = 0
        self.late_max_ms = 0.0
        self._lock = threading.RLock()
        self._out: list[tuple[float, int, bytes]] = []  # heap of (due, seq, bytes)
        self._seq = 0
        self._bus_free_at = 0.0
        self._replies_until = 0.0  # when the last status packet now on the wire ends (half duplex)
        self.collided: list[P.Packet] = []
        self._hooks: list[list] = []  # [instruction name, servo id or None, arrivals to let pass, action]
        self._peer_gone = False  # the client closed while we were writing to it
        self._client_gone = threading.Event()
        self._master = self._slave = None  # pty fds; with a socket, _master is the client's
        self._listen: socket.socket | None = None
        self._socket_dir: str | None = None  # the unix socket's private folder
        self._conn: socket.socket | None = None
        self._thread = None
        self._stop = threading.Event()
        self._wake_r = self._wake_w = None
        self._watch_fd: int | None = None  # serve_forever(watch_fd=...): stop at its EOF
        self.port: str | None = None
        self.error: BaseException | None = None

    # -- lifecycle ---------------------------------------------------------------------
    def start(self) -> str:
        """Open the port and serve it in a daemon thread; returns the port path."""
        self._open()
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
        if self._conn is not None:
            self._conn.close()
            self._master = None
        if self._listen is not None:
            self._listen.close()
        if self._socket_dir is not None:
            shutil.rmtree(self._socket_dir, ignore_errors=True)
            self._socket_dir = None
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._master = self._slave = self._wake_r = self._wake_w = None
        self._conn = self._listen = None

    def __enter__(self) -> "VirtualServoBus":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _open(self) -> None:
        self._wake_r, self._wake_w = os.pipe()
        if self.transport == "tcp":
            self._listen = socket.create_server(("127.0.0.1", 0))
            self.port = f"socket://127.0.0.1:{self._listen.getsockname()[1]}"
            return
        if self.transport == "unix":
            self._socket_dir = tempfile.mkdtemp(prefix="humotion-bus-")  # 0700: only this user connects
            path = os.path.join(self._socket_dir, "bus.sock")
            self._listen = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            self._listen.bind(path)
            self._listen.listen(1)
            self.port = f"unix://{path}"
            return
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line editing, before any client opens it
        tty.setraw(self._master)
        os.set_blocking(self._master, False)
        self.port = os.ttyname(self._slave)

    def _accept(self) -> None:
        """A socket client connects: it replaces any earlier one (one host on the bus)."""
        conn, _ = self._listen.accept()
        if conn.family != socket.AF_UNIX:
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.setblocking(False)
        if self._conn is not None:
            self._conn.close()
        self._conn, self._master = conn, conn.fileno()
        self._peer_gone = False
        self._client_gone.clear()

    def serve_forever(self, watch_fd: int | None = None) -> None:
        """Serve in the calling thread until :meth:`stop`, a signal, or end of file on
        ``watch_fd`` (the parent's pipe: the bus goes when its parent does)."""
        if self._wake_r is None:
            self._open()
        self._watch_fd = watch_fd
        self._serve()

    def _serve(self) -> None:
        if self.realtime:
            # A servo answers whatever else the host is doing: SCHED_FIFO where allowed
            # (root / CAP_SYS_NICE), so a loaded machine does not fake a timeout; above the
            # streaming loop's 40 (any host's: other real-time streams share this machine),
            # which it does not delay: it works while the loop waits for its replies.
            self.realtime = use_realtime_priority(priority=BUS_PRIORITY)
        try:
            # select, not poll: its timeout has microseconds, poll's whole milliseconds.
            listen = self._listen.fileno() if self._listen is not None else None
            while not self._stop.is_set():
                timeout_s = self._flush_due()
                fds = [fd for fd in (self._master, self._wake_r, self._watch_fd, listen) if fd is not None]
                for fd in select.select(fds, [], [], timeout_s)[0]:
                    if fd == self._wake_r:
                        os.read(self._wake_r, 64)
                    elif fd == self._watch_fd:
                        if not os.read(fd, 64):
                            self._stop.set()
                    elif fd == listen:
                        self._accept()
                    else:
                        self._read_client()
        except BaseException as e:  # surfaced to tests through .error
            self.error = e

    def _read_client(self) -> None:
        # Read and handle under the lock, so wait_idle never sees bytes that have left the
        # socket but are not yet counted.
        with self._lock:
            try:
                data = os.read(self._master, 65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                data = None
                if self._conn is not None:  # a reset socket: the client is gone
                    self._drop_client()
            if data:
                self._receive(data)
            elif data is not None and self._conn is not None:  # the socket client closed
                self._drop_client()
        if data is None and self._conn is None:  # pty EIO: no client has the slave open right now
            time.sleep(0.001)

    def _drop_client(self) -> None:
        self._conn.close()
        self._conn = self._master = None
        self._peer_gone = False
        self._client_gone.set()

    def _flush_due(self) -> float:
        """Write every reply whose time has come; returns the wait in seconds until the next
        one is due, at most 0.05 (the loop also checks for stop)."""
        with self._lock:
            while self._out:
                due, _, data = self._out[0]
                now = time.monotonic()
                if due > now:
                    return min(0.05, due - now)
                heapq.heappop(self._out)
                self._write(data)
                self._note_lateness(now, (now - due) * 1e3)
        return 0.05

    def _note_lateness(self, now: float, late_ms: float) -> None:
        if late_ms <= self.LATE_MS:
            return
        self.late_replies += 1
        self.late_max_ms = max(self.late_max_ms, late_ms)
        if self.late_log is not None:
            self.late_log.write(f"{now:.6f} {late_ms:.3f}\n")
            self.late_log.flush()

    def _write(self, data: bytes) -> None:
        if self._master is None or self._peer_gone:  # no client: the bytes go nowhere, as on a cut bus
            return
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._master, view)
                view = view[n:]
                self.bytes_out += n
            except BlockingIOError:
                select.select([], [self._master], [], 0.01)
            except OSError:
                # The client closed while its replies were due (EPIPE, ECONNRESET): what it
                # sent last (a stop's torque off) may still be queued for us, so stop writing
                # but keep reading to its end of file. Letting this error end the thread left
                # those bytes unread: the servos kept their torque.
                self._peer_gone = True
                return

    # -- instruction handling ----------------------------------------------------------
    def _receive(self, data: bytes) -> None:
        now = time.monotonic()
        self.bytes_in += len(data)
        with self._lock:
            for packet in self.reader.feed(data):
                packet.time = now
                if now < self._replies_until:  # servos are still answering: both garble
                    if self.record:
                        self.collided.append(packet)
                    continue
                if self.record:
                    self.packets.append(packet)
                self._execute(packet, now)
                self._run_hooks(packet)

    def _run_hooks(self, packet: P.Packet) -> None:
        for hook in list(self._hooks):
            name, servo_id, _, action = hook
            if name != packet.name or servo_id not in (None, packet.servo_id):
                continue
            if hook[2] > 0:
                hook[2] -= 1
                continue
            self._hooks.remove(hook)
            action()

    def _byte_time(self) -> float:
        return 10.0 / self.baudrate if self.wire_timing else 0.0

    def _execute(self, packet: P.Packet, now: float) -> None:
        start = max(now, self._bus_free_at) + len(packet.raw) * self._byte_time()
        t = start
        on_time = []  # replies no fault delayed: they reach the host together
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
            sent = self._apply_faults(sid, reply, t + self.latency_s)
            if sent is None:
                continue
            if sent[1] == t + self.latency_s:
                on_time.append(sent[0])
            else:
                self._push(*sent)
        if on_time:
            self._push(b"".join(on_time), t + self.latency_s)
        if t > start:  # status packets are on the wire until t
            self._replies_until = t
        self._bus_free_at = t

    def _push(self, data: bytes, due: float) -> None:
        heapq.heappush(self._out, (due, self._seq, data))
        self._seq += 1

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

    def _apply_faults(self, sid: int, reply: bytes, due: float) -> tuple[bytes, float] | None:
        """The reply and its due time after the faults injected on ``sid``; None if dropped."""
        for f in self.faults:
            if f.servo_id != sid or f.count <= 0 or f.after < 0:
                continue
            if f.after > 0:
                f.after -= 1
                continue
            f.count -= 1
            f.hits += 1
            if f.kind == "drop":
                return None
            if f.kind == "corrupt":
                reply = reply[:-1] + bytes((reply[-1] ^ 0x5A,))
            elif f.kind == "delay":
                due += f.seconds
            elif f.kind == "missing":
                f.after = -1  # from now on the servo is gone
                return None
            elif f.kind == "hardware_error":
                self.servos[sid].set_hardware_error(f.bits)
                # this reply already carries the alert bit
                body = P.parse_packets(reply)[0]
                reply = P.build_status(sid, body.error | P.ERR_ALERT, body.params)
        return reply, due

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

    def on_instruction(self, name: str, action, *, after: int = 0, servo_id: int | None = None) -> None:
        """Call ``action()`` (from the bus thread) as soon as the bus has received and executed
        the (``after`` + 1)-th instruction called ``name`` (e.g. ``"SYNC_READ"``; addressed to
        ``servo_id`` if given) from now on, before any of its replies is written: the host is
        then waiting for them. Once."""
        with self._lock:
            self._hooks.append([name, servo_id, after, action])

    def clear_faults(self) -> None:
        with self._lock:
            self.faults.clear()

    # -- inspection --------------------------------------------------------------------
    def wait_idle(self, timeout: float = 2.0, quiet: float = 0.03) -> None:
        """Wait until every byte a client wrote has been handled and no reply is pending
        (nothing new for ``quiet`` seconds); instructions that expect no reply (SYNC_WRITE,
        broadcasts) are otherwise still in flight when the client returns. Raises
        RuntimeError if the bus thread has failed (its servos' state would be stale)."""
        import fcntl
        import struct
        import termios

        end = time.monotonic() + timeout
        last, since = -1, time.monotonic()
        while time.monotonic() < end:
            self._raise_if_dead()
            with self._lock:
                try:
                    pending = 0 if self._master is None else struct.unpack(
                        "i", fcntl.ioctl(self._master, termios.FIONREAD, b"\0\0\0\0"))[0]
                except (OSError, TypeError):
                    pending = 0
                count = self.bytes_in + len(self._out)
            if pending or count != last:
                last, since = count, time.monotonic()
            elif time.monotonic() - since >= quiet:
                return
            time.sleep(0.005)

    def wait_client_gone(self, timeout: float = 5.0) -> None:
        """Wait until the socket client has closed and the bus has handled every byte it sent
        before (the end of file comes after them). Only for the socket transports. Raises
        TimeoutError if it has not closed within ``timeout`` s, RuntimeError if the bus
        thread has failed."""
        if self.transport == "pty":
            raise ValueError("a pty shows no end of file when its client closes: use wait_idle")
        if not self._client_gone.wait(timeout):
            self._raise_if_dead()
            raise TimeoutError(f"the virtual bus client did not close within {timeout:g} s")
        self._raise_if_dead()

    def _raise_if_dead(self) -> None:
        if self.error is not None:
            raise RuntimeError(f"the virtual bus thread failed: {self.error!r}") from self.error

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


class VirtualBusProcess:
    """``python -m humotion.hardware.virtual_bus`` in a child process; ``.port`` is its port.

    The child serves until this process closes its stdin pipe, or dies: it ignores
    SIGINT, SIGTERM and SIGHUP and runs in its own session, so a Ctrl-C, ``kill`` or closed
    terminal aimed at the streaming process cannot take the "servos" away before the safe
    stop reaches them.

    Args: as :class:`VirtualServoBus` (``ids``, ``baudrate``, ``positions``, ``latency_ms``,
        ``realtime``, ``transport``); ``late_log``: a path for the child's late-reply notes;
        ``cpus``: CPUs the child may run on (None: any). On a virtual machine whose host
        deschedules a virtual CPU now and then, pinning the bus to the streaming process's
        CPU makes such a pause hold both at once, which the link sees and does not blame on
        the servos (:class:`~humotion.hardware.link._PortHandler`): a real servo does not
        pause with the host, and on a CPU of its own the virtual one would pause alone.
    """

    def __init__(self, ids=range(1, 21), *, baudrate: int = 2_000_000, positions: dict[int, int] | None = None,
                 latency_ms: float = 0.0, realtime: bool = True, transport: str = "unix", late_log: str | None = None,
                 cpus=None):
        self.cmd = [sys.executable, "-m", "humotion.hardware.virtual_bus", "--ids", ",".join(str(int(i)) for i in ids),
                    "--baud", str(baudrate), "--latency-ms", repr(float(latency_ms)), "--transport", transport,
                    "--exit-on-eof"]
        if positions:
            self.cmd += ["--positions", ",".join(f"{int(i)}={int(t)}" for i, t in positions.items())]
        if not realtime:
            self.cmd.append("--no-realtime")
        if late_log is not None:
            self.cmd += ["--late-log", str(late_log)]
        if cpus is not None:
            self.cmd += ["--cpus", ",".join(str(int(c)) for c in cpus)]
        self.proc: subprocess.Popen | None = None
        self.port: str | None = None

    def start(self) -> str:
        self.proc = subprocess.Popen(self.cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     start_new_session=True)
        self.port = self.proc.stdout.readline().strip()
        if not self.port:
            code = self.proc.wait(timeout=5)
            raise RuntimeError(f"the virtual bus process did not start (exit code {code})")
        return self.port

    def stop(self) -> None:
        if self.proc is None:
            return
        try:
            self.proc.stdin.close()  # end of file: the child stops serving
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        finally:
            self.proc.stdout.close()
            self.proc = None

    def __enter__(self) -> "VirtualBusProcess":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _parse_positions(text: str) -> dict[int, int]:
    return {int(i): int(t) for i, t in (part.split("=") for part in text.split(",") if part)}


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
                                     description="Serve a virtual Dynamixel chain; prints the port.")
    parser.add_argument("--ids", default="1-20", help="servo IDs, e.g. 1-20 or 1,2,5")
    parser.add_argument("--baud", type=int, default=2_000_000)
    parser.add_argument("--no-wire-timing", action="store_true")
    parser.add_argument("--no-realtime", action="store_true",
                        help="do not ask for SCHED_FIFO, nor lock the process's memory in RAM")
    parser.add_argument("--latency-ms", type=float, default=0.0, help="USB adapter latency timer to model, ms")
    parser.add_argument("--positions", default="", help="start positions, e.g. 1=2048,2=1900")
    parser.add_argument("--transport", choices=TRANSPORTS, default="unix",
                        help="an AF_UNIX socket (unix://PATH), a loopback TCP socket (socket://127.0.0.1:N) "
                             "or a pty (a tty device path)")
    parser.add_argument("--late-log", metavar="TXT",
                        help=f"note each reply written over {VirtualServoBus.LATE_MS:g} ms late: monotonic s, ms late")
    parser.add_argument("--cpus", default="", help="CPUs to run on, e.g. 1 or 0,1 (default: any)")
    parser.add_argument("--exit-on-eof", action="store_true",
                        help="serve until stdin closes (the parent is done or gone); ignore SIGINT, SIGTERM, SIGHUP")
    args = parser.parse_args(argv)
    late_log = open(args.late_log, "w") if args.late_log else None
    bus = VirtualServoBus(_parse_ids(args.ids), baudrate=args.baud, wire_timing=not args.no_wire_timing, record=False,
                          realtime=not args.no_realtime, latency_ms=args.latency_ms,
                          positions=_parse_positions(args.positions), transport=args.transport, late_log=late_log)
    if args.exit_on_eof:
        for name in ("SIGINT", "SIGTERM", "SIGHUP"):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    if args.cpus:
        pin_to_cpus(_parse_ids(args.cpus))
    if not args.no_realtime:
        lock_memory()  # no page fault (a swapped-out or reclaimed page) stalls a reply
    bus._open()
    try:
        with no_gc_pauses():  # a servo does not pause to collect garbage; collect before the port is out
            print(bus.port, flush=True)
            bus.serve_forever(watch_fd=sys.stdin.fileno() if args.exit_on_eof else None)
    except KeyboardInterrupt:
        pass
    finally:
        bus.stop()
        if late_log is not None:
            late_log.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
