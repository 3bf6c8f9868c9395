"""humotion.progress: bars only where someone sees them; the watched bar follows a counter."""

import io
import sys
import threading

from humotion.progress import Watch, bar, wanted


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_wanted_only_on_a_terminal_and_not_quiet():
    assert wanted(stream=Terminal()) is True
    assert wanted(quiet=True, stream=Terminal()) is False
    assert wanted(stream=io.StringIO()) is False


def test_bar_writes_to_stderr_when_enabled_and_nothing_when_not(monkeypatch):
    err = Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    with bar(7, "render") as b:
        b.update(7)
    assert "render" in err.getvalue() and "/7" in err.getvalue()
    quiet = io.StringIO()  # not a terminal: no bar
    monkeypatch.setattr(sys, "stderr", quiet)
    with bar(7, "render") as b:
        b.update(7)
    assert quiet.getvalue() == ""


def test_watch_polls_the_counter_from_another_thread_and_ends_on_its_value(monkeypatch):
    monkeypatch.setattr(sys, "stderr", Terminal())
    polled_elsewhere = threading.Event()
    state = {"n": 0}

    def count():
        if threading.current_thread() is not threading.main_thread():
            polled_elsewhere.set()
        return state["n"]

    with Watch(count, 100, "stream", hz=50.0) as w:
        state["n"] = 40
        assert polled_elsewhere.wait(30.0), "the watch thread never read the counter"
        state["n"] = 100
    assert w.bar.n == 100 and not w._thread.is_alive()


def test_a_disabled_watch_starts_no_thread():
    before = threading.active_count()
    with Watch(lambda: 1, 10, "stream", enabled=False) as w:
        assert w._thread is None and threading.active_count() == before


def test_on_start_runs_in_the_watching_thread(monkeypatch):
    monkeypatch.setattr(sys, "stderr", Terminal())
    started_in = []
    with Watch(lambda: 0, 1, "stream", on_start=lambda: started_in.append(threading.current_thread())) as w:
        pass
    assert started_in == [w._thread]
