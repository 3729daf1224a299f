"""Viser runs GUI callbacks on a thread pool and browsers answer late: poll briefly."""

from __future__ import annotations

import time


def wait_for(cond, timeout: float = 10.0, every: float = 0.05) -> bool:
    """True as soon as ``cond()`` is; its last value after ``timeout`` seconds otherwise."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(every)
    return bool(cond())
