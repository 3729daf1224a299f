"""Minimal progress reporting for long work (generation, training, evaluation).

A ``Progress`` prints ``label  i/n  pct  rate  eta`` to stderr: redrawn in place on a terminal,
and at most every ``every_s`` seconds as plain lines otherwise (logs, CI). Work that ends within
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

    def update(self, done: int, extra: str = "") -> None:
        if self.quiet:
            return
        now = time.monotonic()
        final = done >= self.total
        if not final and now - self.last < (0.2 if self.tty else self.every_s):
            return
        if final and not self.printed and now - self.start < self.quick_s:
            return
        self.last, self.printed = now, True
        elapsed = max(now - self.start, 1e-9)
        rate = done / elapsed
        eta = (self.total - done) / rate if rate > 0 else 0.0
        line = (f"{self.label} {done}/{self.total} {100 * done / self.total:5.1f}% "
                f"{rate:,.0f} {self.unit}/s eta {eta:4.0f}s {extra}").rstrip()
        if self.tty:
            sys.stderr.write("\r" + line + ("\n" if final else ""))
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()


def log(message: str, quiet: bool = False) -> None:
    """One line of narration to stderr (stdout is kept for results)."""
    if not quiet:
        print(message, file=sys.stderr, flush=True)
