"""Fixtures for the hardware tests: the bundled servo map, a virtual servo bus on a pty, an
SDK link on it, and constructed robot motions (until retargeting provides real ones)."""

from __future__ import annotations

import pytest
from hw_helpers import LATENCY_MS

from humotion.hardware.link import ServoLink
from humotion.hardware.servo_map import load_servo_map
from humotion.hardware.virtual_bus import VirtualServoBus

@pytest.fixture(scope="session")
def servo_map():
    return load_servo_map()

@pytest.fixture
def bus(servo_map):
    with VirtualServoBus(servo_map.ids, positions={s.id: s.to_ticks(0.0) for s in servo_map.servos}) as b:
        yield b
    assert b.error is None, f"virtual bus thread failed: {b.error!r}"

@pytest.fixture
def link(bus, servo_map):
    lk = ServoLink(servo_map, bus.port, latency_timer_ms=LATENCY_MS)
    lk.open()
    yield lk
    lk.close()


@pytest.fixture(autouse=True)
def _no_hang():
    """Fail a test that runs over 60 s instead of hanging the suite (pty reads, threads)."""
    import signal

    def expired(signum, frame):
        raise TimeoutError("hardware test ran over 60 s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(60)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)
