"""Progress over an experiment's runs: a line per run in a log, nothing when quiet, a bar on a terminal."""

from __future__ import annotations

import io

from lida.experiments import progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_log_gets_one_line_per_run_with_what_is_left(monkeypatch):
    monkeypatch.setattr(progress, "QUIET", False)
    out = io.StringIO()
    p = progress.Progress(3, out)
    for k in range(3):
        p.starting(f"run{k}", 100)
        p.finished(f"run{k}", 100, 1.5)
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and lines[0].startswith("[1/3] run0 (100 ticks): 1.5 s (about")
    assert lines[-1].endswith("(about 0 s to go)")


def test_quiet_prints_nothing(monkeypatch):
    monkeypatch.setattr(progress, "QUIET", True)
    out = Terminal()
    p = progress.Progress(2, out)
    p.finished("run0", 10, 1.0)
    p.say("a retry")
    assert out.getvalue() == "" and p.bar is None


def test_a_terminal_gets_a_bar_that_ends_at_the_last_run(monkeypatch):
    monkeypatch.setattr(progress, "QUIET", False)
    p = progress.Progress(2, Terminal())
    assert p.bar is not None
    p.finished("run0", 10, 1.0)
    p.finished("run1", 10, 1.0)
    assert p.bar.tasks[0].completed == 2 and p.bar.finished
