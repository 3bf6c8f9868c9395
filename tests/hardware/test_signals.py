"""Stop signals: SIGTERM and SIGHUP stop a stream as safely as Ctrl-C, from outside the process."""

import json
import os
import signal
import subprocess
import sys

import pytest
from hw_helpers import make_motion, when_streaming

from humotion.hardware import protocol as P
from humotion.hardware.signals import StopSignals
from humotion.hardware.stream import sample_targets
from humotion.hardware.virtual_bus import VirtualServoBus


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
    motion = make_motion(servo_map, seconds=30.0)
    path = str(motion.save(tmp_path / "m.npz"))
    report = tmp_path / "r.json"
    first = sample_targets(motion, servo_map, 125.0)[0][0]
    start = {s.id: s.to_ticks(q) for s, q in zip(servo_map.servos, first)}
    with VirtualServoBus(servo_map.ids, positions=start) as bus:
        proc = subprocess.Popen([sys.executable, "-m", "humotion.pipeline.cli", "stream", path, "--port", bus.port,
                                 "--on-end", "torque_off", "--report", str(report)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            when_streaming(bus, lambda: proc.send_signal(sig), goals=40, timeout=120).join()
            _, err = proc.communicate(timeout=40)
        finally:
            proc.kill()
        bus.wait_idle()
        torque = {i: v.torque_on for i, v in bus.servos.items()}
        last = bus.instructions()[-1]
    assert proc.returncode == 128 + sig, err
    # Once in CI (SIGTERM, a loaded machine) the servos kept their torque; not reproduced since:
    # the report's end action and the child's stderr say what the stop did.
    assert not any(torque.values()), (torque, report.read_text() if report.exists() else "no report", err)
    assert last.servo_id == P.BROADCAST_ID and last.params == bytes([64, 0, 0])  # the broadcast torque off
    data = json.loads(report.read_text())
    assert data["stopped_reason"] == "interrupted" and data["stop_signal"] == sig.name and data["cycles"] >= 30
    assert data["end_action"] == "torque off" and f"interrupted by {sig.name}" in err
