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


def pytest_configure(config):
    config.addinivalue_line("markers", "time_limit(seconds): fail the test after this long instead of 60 s")


@pytest.fixture(autouse=True)
def _no_hang(request):
    """Fail a test that runs over 60 s (or its ``time_limit``) instead of hanging the suite."""
    import signal

    marker = request.node.get_closest_marker("time_limit")
    limit = int(marker.args[0]) if marker else 60

    def expired(signum, frame):
        raise TimeoutError(f"hardware test ran over {limit} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(limit)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)
