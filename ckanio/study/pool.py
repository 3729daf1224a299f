"""Worker processes for the matrix's runs (cells and LR-tuning runs): each task in-process or in one of
``jobs`` spawned workers, torch threads split between them; a failed task stops the running workers at
once; a heartbeat prints what each running task is doing from its log file's last line. A signal that ends the
parent (SIGINT, or SIGTERM/SIGHUP, which workbench's main turns into an exception) drops the queued tasks and stops
the running workers within seconds (each cell resumes from its last epoch next time); finished cells are untouched.
Every worker also dies with its parent (Linux: PR_SET_PDEATHSIG), whatever kills the parent.

    run_tasks(fn, tasks, args_of, log_of, jobs, quiet, heartbeat_s, report)
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path
from typing import Callable

from ckanio.utils.progress import log


def last_line(path: Path) -> str:
    try:
        with open(path, "rb") as f:
            f.seek(max(0, f.seek(0, 2) - 400))
            lines = f.read().decode(errors="replace").strip().splitlines()
        return lines[-1] if lines else ""
    except OSError:
        return ""


def die_with_parent(parent: int) -> None:
    """A worker's initializer: SIGTERM when the parent process dies (Linux), and exit if it is already gone."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:
        os._exit(1)


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Drop the queued calls and stop the worker processes now, instead of waiting for the running cells."""
    if hasattr(pool, "terminate_workers"):  # Python >= 3.14
        pool.terminate_workers()
        return
    procs = list((getattr(pool, "_processes", None) or {}).values())  # the executor's own children; shutdown
    pool.shutdown(wait=False, cancel_futures=True)                    # forgets them, so take them first
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.join(timeout=10)


def run_tasks(fn: Callable, tasks: list, args_of: Callable, log_of: Callable, name_of: Callable, jobs: int,
              quiet: bool, heartbeat_s: float, report: Callable) -> None:
    """``fn(*args_of(task), threads=...)`` for every task; ``report(task, result)`` as each one finishes;
    ``log_of(task)`` is the file a worker's progress goes to and ``name_of(task)`` how the heartbeat names it."""
    if jobs <= 1:
        for task in tasks:
            report(task, fn(*args_of(task), threads=None, quiet=quiet))
        return
    threads = max(1, (os.cpu_count() or 1) // jobs)
    pool = ProcessPoolExecutor(jobs, mp_context=get_context("spawn"), initializer=die_with_parent,
                               initargs=(os.getpid(),))
    futures = {pool.submit(fn, *args_of(task), threads=threads, quiet=False): task for task in tasks}
    try:
        waiting = set(futures)
        while waiting:
            finished, waiting = wait(waiting, timeout=heartbeat_s, return_when=FIRST_COMPLETED)
            for f in finished:
                report(futures[f], f.result())  # a failed task raises here: the matrix stops (below)
            if not finished:  # a heartbeat: what each running task is doing
                for f in waiting:  # (the pool marks queued calls running too: those have no log yet)
                    t = futures[f]
                    if f.running() and Path(log_of(t)).is_file():
                        log(f"  running {name_of(t)}: {last_line(log_of(t))}", quiet)
    except BaseException as e:  # a failed task, Ctrl-C or SIGTERM: queued tasks dropped, running workers stopped
        running = [name_of(t) for g, t in futures.items() if g.running()]
        stop_workers(pool)
        if running:
            why = "a cell failed" if isinstance(e, Exception) else f"stopped ({type(e).__name__} {e})".strip()
            log(f"matrix: {why}; stopped {', '.join(running)} (rerun to resume them)", quiet)
        raise
    pool.shutdown(wait=True)
