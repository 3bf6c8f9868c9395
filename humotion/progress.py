"""Progress bars: one look for every long step (rendering, play, stream, ...), on stderr.

A bar is shown only where someone can see it: stderr is a terminal and the command was not
asked to be quiet (:func:`wanted`); a script piping the output gets none. Two shapes:

* :func:`bar` -- a ``tqdm`` bar the caller updates itself (``bar.update(1)`` per item), for
  loops where a few microseconds per item do not matter (rendering a frame, a physics frame);
* :class:`Watch` -- a bar fed by a background thread that reads a counter the work already
  keeps (e.g. the stream's cycle count) at most :data:`WATCH_HZ` times a second, so a real-time
  loop does no terminal I/O and no extra work per cycle.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable

WATCH_HZ = 5.0  # a person reads no faster; each refresh costs the watched loop nothing


def wanted(quiet: bool = False, stream=None) -> bool:
    """True when a bar would be seen: ``stream`` (default stderr) is a terminal and not ``quiet``."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return not quiet and bool(isatty and isatty())


def bar(total: int | None, desc: str, unit: str = "frame", *, enabled: bool | None = None):
    """A tqdm bar on stderr (closed with ``with`` or ``.close()``), cleared when done.

    Args:
        total: items expected (None: unknown, the bar counts without a percentage).
        desc: what is being done, e.g. ``"render"``.
        unit: one item, e.g. ``"frame"``, ``"cycle"``.
        enabled: show it (default: :func:`wanted`); a disabled bar costs nothing to update.
    """
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=False, dynamic_ncols=True,
                mininterval=1.0 / WATCH_HZ, disable=not (wanted() if enabled is None else enabled))


class Watch:
    """A bar that a background thread moves to ``count()`` every ``1 / hz`` seconds.

    ``count`` must be cheap and safe to call from another thread (reading an int attribute
    is). Use as a context manager around the work; on exit the bar shows the final count and
    is cleared. Disabled (no thread at all) where :func:`wanted` says no one would see it.
    ``on_start`` is called first in the watching thread, e.g. to drop the real-time priority a
    thread inherits from the loop that starts it.
    """

    def __init__(self, count: Callable[[], int], total: int | None, desc: str, unit: str = "cycle", *,
                 enabled: bool | None = None, hz: float = WATCH_HZ, on_start: Callable[[], None] | None = None):
        self.count, self.period, self.on_start = count, 1.0 / hz, on_start
        self.bar = bar(total, desc, unit, enabled=enabled)
        self._stop = threading.Event()
        self._thread = None if self.bar.disable else threading.Thread(target=self._run, name="progress", daemon=True)

    def _run(self) -> None:
        if self.on_start is not None:
            self.on_start()
        while not self._stop.wait(self.period):
            self._show()

    def _show(self) -> None:
        n = self.count()
        if n != self.bar.n:
            self.bar.update(n - self.bar.n)

    def __enter__(self) -> "Watch":
        if self._thread is not None:
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._show()
        self.bar.close()
