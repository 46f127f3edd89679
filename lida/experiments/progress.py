"""Progress over an experiment's runs: a bar with an ETA on a terminal (rich), a plain line per run otherwise.

A full experiment is hours of minds run one after another; its user wants to see how far it is and
when it will end, and a log file (CI, nohup) wants one line per finished run, not a redrawn bar.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

#: Set by ``lida experiment --quiet``: no progress at all (the summary is still printed).
QUIET = False


class Progress:
    """Counts finished runs of `total`; one instance per batch of runs (thread-safe enough: called under a lock)."""

    def __init__(self, total: int, stream: TextIO | None = None) -> None:
        """Draw a bar when `stream` (stdout) is a terminal, else print lines; nothing with QUIET."""
        self.total, self.done, self.started = total, 0, time.monotonic()
        self.stream = stream or sys.stdout
        self.bar: Any = None
        self.task: Any = None
        if not QUIET and total and self.stream.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self.bar = Progress(
                TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                console=Console(file=self.stream),
            )
            self.task = self.bar.add_task("runs", total=total)
            self.bar.start()

    def left(self) -> float:
        """Seconds the remaining runs will take at the mean pace so far."""
        return (time.monotonic() - self.started) / max(self.done, 1) * (self.total - self.done)

    def starting(self, name: str, ticks: int) -> None:
        """A run begins (shown on the bar; the plain log prints it with its end)."""
        if self.bar is not None:
            self.bar.update(self.task, description=f"{name} ({ticks} ticks)")

    def finished(self, name: str, ticks: int, seconds: float) -> None:
        """A run ended after `seconds`."""
        self.done += 1
        if QUIET:
            return
        if self.bar is not None:
            self.bar.update(self.task, advance=1)
            if self.done == self.total:
                self.bar.stop()
            return
        print(f"[{self.done}/{self.total}] {name} ({ticks} ticks): {seconds:.1f} s (about {self.left():.0f} s to go)",
              file=self.stream, flush=True)

    def say(self, text: str) -> None:
        """A line about the runs (a retry, say), above the bar or in the log."""
        if QUIET:
            return
        if self.bar is not None:
            self.bar.console.print(text)
        else:
            print(text, file=self.stream, flush=True)
