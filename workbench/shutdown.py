"""Clean shutdown: SIGTERM and SIGHUP (a service manager, a container stop, a closed terminal)
end the workbench the way Ctrl-C does, through every ``finally`` and ``with`` block, so each
server is stopped and each child process killed; children also die with a SIGKILLed parent.

    install()        in main(): SIGTERM/SIGHUP raise Shutdown in the main thread
    child_preexec    Popen(preexec_fn=...): own process group + PR_SET_PDEATHSIG(SIGKILL) on Linux
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys


class Shutdown(BaseException):
    """Raised in the main thread by SIGTERM or SIGHUP (a BaseException, like KeyboardInterrupt)."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


def _raise(signum, _frame) -> None:
    raise Shutdown(signum)


def install() -> dict:
    """Route SIGTERM/SIGHUP to Shutdown; returns the previous handlers (for ``restore``)."""
    return {sig: signal.signal(sig, _raise) for sig in (signal.SIGTERM, signal.SIGHUP)}


def restore(previous: dict) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)


PR_SET_PDEATHSIG = 1


def child_preexec() -> None:
    """In the forked child before exec: a new session (so its group can be killed as one) and,
    on Linux, SIGKILL when the parent dies, whatever kills the parent (SIGKILL included)."""
    os.setsid()
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() == 1:  # the parent died between fork and prctl
            os._exit(1)
