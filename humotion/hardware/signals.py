"""Stop signals during a stream: SIGINT, SIGTERM and SIGHUP all lead to the same safe stop.

Without a handler SIGTERM and SIGHUP end the process at once: no torque off, no report, the
servos left as they were. ``kill``, ``timeout``, systemd, ``docker stop`` and a closed
terminal send them. Inside :class:`StopSignals` the first of the three raises
:class:`KeyboardInterrupt` in the main thread (the stream's Ctrl-C path: safe stop, report,
re-raise) and records which signal it was; later ones are only counted, and after
:meth:`StopSignals.disarm` (called as the safe stop begins) none raises, so a second Ctrl-C
or a repeated ``kill`` cannot break the safe stop half way. Outside the main thread (where
Python allows no handlers) it changes nothing.
"""

from __future__ import annotations

import signal
import threading

STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


class StopSignals:
    """Context manager: turn the stop signals into one KeyboardInterrupt.

    Attributes:
        received: the name of the first stop signal (``"SIGTERM"``), or None.
        count: how many stop signals arrived.
    """

    def __init__(self, signals=STOP_SIGNALS):
        self.signals = tuple(signals)
        self.received: str | None = None
        self.count = 0
        self.armed = True
        self._previous: dict = {}

    def __enter__(self) -> "StopSignals":
        if threading.current_thread() is threading.main_thread():
            for sig in self.signals:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def disarm(self) -> None:
        """From now on a stop signal is recorded but raises nothing (the stop is under way)."""
        self.armed = False

    def _handle(self, signum, frame) -> None:
        self.count += 1
        if self.received is None:
            self.received = signal.Signals(signum).name
            if self.armed:
                self.armed = False
                raise KeyboardInterrupt(self.received)

    @property
    def exit_code(self) -> int:
        """The shell's code for a process ended by the signal: 128 + its number (SIGINT 130)."""
        return 128 + int(getattr(signal, self.received or "SIGINT"))
