"""Minimal progress reporting for long work (generation, training, evaluation).

A ``Progress`` shows ``label  i/n  pct  rate  eta`` on stderr: on a terminal as a rich.progress bar
(rich comes with tyro), redrawn in place; otherwise (logs, CI) as plain lines at most every ``every_s``
seconds, which stay readable in a log file (a redrawn bar would not). Work that ends within
``quick_s`` without having printed stays silent (a fast dataset read adds no line before an
error). ``quiet`` silences it.
"""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, label: str, total: int, unit: str = "", quiet: bool = False, every_s: float = 5.0,
                 quick_s: float = 1.0) -> None:
        self.label, self.total, self.unit, self.quiet, self.every_s = label, max(total, 1), unit, quiet, every_s
        self.quick_s, self.printed = quick_s, False
        self.start = self.last = time.monotonic()
        self.tty = sys.stderr.isatty()
        self._bar = None

    def update(self, done: int, extra: str = "") -> None:
        if self.quiet:
            return
        now = time.monotonic()
        final = done >= self.total
        if not final and now - self.last < (0.1 if self.tty else self.every_s):
            return
        if final and not self.printed and now - self.start < self.quick_s:
            return
        self.last, self.printed = now, True
        if self.tty:
            self._draw(done, extra, final)
            return
        elapsed = max(now - self.start, 1e-9)
        rate = done / elapsed
        eta = (self.total - done) / rate if rate > 0 else 0.0
        line = (f"{self.label} {done}/{self.total} {100 * done / self.total:5.1f}% "
                f"{rate:,.0f} {self.unit}/s eta {eta:4.0f}s {extra}").rstrip()
        sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def _draw(self, done: int, extra: str, final: bool) -> None:
        """The rich bar on a terminal: started on the first visible update, stopped at the last."""
        if self._bar is None:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                TaskProgressColumn,
                TextColumn,
                TimeRemainingColumn,
            )
            from rich.progress import Progress as RichProgress

            self._bar = RichProgress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                     TaskProgressColumn(), TextColumn("{task.fields[rate]}"),
                                     TimeRemainingColumn(), TextColumn("{task.fields[extra]}"),
                                     console=Console(stderr=True), transient=False)
            self._task = self._bar.add_task(self.label, total=self.total, extra="", rate="")
            self._bar.start()
        rate = done / max(time.monotonic() - self.start, 1e-9)
        self._bar.update(self._task, completed=done, total=self.total, extra=extra, rate=f"{rate:,.0f} {self.unit}/s")
        if final:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    def __del__(self) -> None:  # a bar left mid-way (an error) gives the terminal back
        try:
            self.close()
        except Exception:
            pass


def log(message: str, quiet: bool = False) -> None:
    """One line of narration to stderr (stdout is kept for results)."""
    if not quiet:
        print(message, file=sys.stderr, flush=True)
