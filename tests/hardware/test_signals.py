"""Stop signals: SIGTERM and SIGHUP stop a stream as safely as Ctrl-C, from outside the process."""

import json
import os
import signal
import subprocess
import sys

import pytest
from hw_helpers import make_motion

from humotion.hardware import protocol as P
from humotion.hardware.signals import StopSignals
from humotion.hardware.stream import sample_targets
from humotion.hardware.virtual_bus import VirtualServoBus

# A slow bus, so the replies to a read stay on the wire long after the signal (26 ms for 20
# servos), and a rate its cycle fits (448 bytes, 39 ms).
BAUD = 115_200
RATE = 20.0


def test_the_first_stop_signal_raises_once_and_later_ones_only_count():
    before = signal.getsignal(signal.SIGTERM)
    with StopSignals() as stops:
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            signal.sigtimedwait([], 0)  # let the handler run here, inside the raises block
        stops.disarm()
        os.kill(os.getpid(), signal.SIGHUP)  # during the safe stop: recorded, nothing raised
    assert stops.received == "SIGTERM" and stops.count == 2 and stops.exit_code == 143
    assert signal.getsignal(signal.SIGTERM) is before


@pytest.mark.time_limit(180)  # a child that imports the whole CLI (torch) on a loaded machine
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_from_outside_stops_the_stream_safely(servo_map, tmp_path, sig):
    # The bus lives in this process, the stream in a child: the servos' state is read after
    # the streaming process is gone. Without handlers SIGTERM / SIGHUP killed it with torque on.
    # The signal is sent the moment the bus gets the 40th SYNC_READ, so it always cuts a read
    # short: at 115200 bit/s the 20 replies are on the (half-duplex) wire for 26 ms, and a
    # torque off sent at once collided with them and was lost (all 20 servos kept torque).
    motion = make_motion(servo_map, seconds=30.0)
    path = str(motion.save(tmp_path / "m.npz"))
    report = tmp_path / "r.json"
    first = sample_targets(motion, servo_map, RATE)[0][0]
    start = {s.id: s.to_ticks(q) for s, q in zip(servo_map.servos, first)}
    with VirtualServoBus(servo_map.ids, positions=start, baudrate=BAUD) as bus:
        proc = subprocess.Popen([sys.executable, "-m", "humotion.pipeline.cli", "stream", path, "--port", bus.port,
                                 "--baud", str(BAUD), "--rate", str(RATE), "--on-end", "torque_off",
                                 "--report", str(report)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        bus.on_instruction("SYNC_READ", lambda: proc.send_signal(sig), after=39)
        try:
            _, err = proc.communicate(timeout=150)
        finally:
            proc.kill()
        bus.wait_client_gone()  # every byte the child sent has been handled (raises if the bus failed)
        torque = {i: v.torque_on for i, v in bus.servos.items()}
        packets, collided = bus.instructions(), bus.collided
    assert proc.returncode == 128 + sig, err
    assert not any(torque.values()), (torque, report.read_text() if report.exists() else "no report", err)
    assert collided == []  # the stop waited for the cut-short read's replies before it spoke
    off = max(i for i, p in enumerate(packets) if p.servo_id == P.BROADCAST_ID and p.name == "WRITE")
    assert packets[off].params == bytes([64, 0, 0])  # the broadcast torque off, then every servo read back
    assert sorted(p.servo_id for p in packets[off + 1:]) == list(servo_map.ids)
    assert all(p.name == "READ" and p.params == bytes([64, 0, 1, 0]) for p in packets[off + 1:])
    data = json.loads(report.read_text())
    assert data["stopped_reason"] == "interrupted" and data["stop_signal"] == sig.name and data["cycles"] >= 30
    assert data["end_action"] == "torque off (read back from all 20 servos)" and f"interrupted by {sig.name}" in err
    assert set(data["torque_state"].values()) == {"off"} and len(data["torque_state"]) == 20
