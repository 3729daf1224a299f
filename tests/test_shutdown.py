"""No process outlives the workbench: SIGINT, SIGTERM and SIGHUP stop every server cleanly, and
the Rerun binary dies with its parent even when the parent is SIGKILLed (PR_SET_PDEATHSIG)."""

from __future__ import annotations

import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import sigint_default  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ENV = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "PYTHONUNBUFFERED": "1"}


def children(pid: int) -> list[int]:
    """Live (not zombie) processes whose parent is ``pid``."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def port_free(port: int) -> bool:
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


def wait_until(check, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if check():
            return True
        time.sleep(0.1)
    return check()


def start(args: list[str], pattern: str) -> tuple[subprocess.Popen, re.Match]:
    proc = subprocess.Popen([sys.executable, "-m", "workbench.cli", *args], cwd=ROOT, env=ENV, preexec_fn=sigint_default, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        m = re.search(pattern, line)
        if m:
            return proc, m
        if not line and proc.poll() is not None:
            break
    proc.kill()
    raise AssertionError("the server printed no URL")


@pytest.fixture(scope="module")
def rrd(tiny_run, tmp_path_factory) -> Path:
    from workbench.rerun.recording import write_recording
    return write_recording([tiny_run], tmp_path_factory.mktemp("rrd") / "tiny.rrd", quiet=True)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGKILL],
                         ids=["SIGINT", "SIGTERM", "SIGHUP", "SIGKILL"])
def test_rerun_viewer_never_outlives_the_workbench(rrd, sig):
    proc, m = start(["view", str(rrd), "--rerun"], r"http://127\.0\.0\.1:(\d+)/\?url=rerun%2Bhttp%3A%2F%2F127\.0\.0\.1%3A(\d+)")
    web, grpc = int(m.group(1)), int(m.group(2))
    kids = children(proc.pid)
    assert kids, "the rerun binary was not started as a child"
    assert not port_free(web) and not port_free(grpc)
    proc.send_signal(sig)
    rc = proc.wait(timeout=10)
    assert rc == (-9 if sig == signal.SIGKILL else 0), rc
    assert wait_until(lambda: not any(alive(k) for k in kids)), "a child process outlived the workbench"
    assert wait_until(lambda: port_free(web) and port_free(grpc)), "a port is still taken"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_browser_workbench_stops_cleanly_on_sigterm_and_sighup(tiny_run, sig):
    proc, m = start(["view", str(tiny_run)], r"workbench for .*: http://127\.0\.0\.1:(\d+)")
    port = int(m.group(1))
    assert not port_free(port)
    proc.send_signal(sig)
    assert proc.wait(timeout=10) == 0
    assert wait_until(lambda: port_free(port))
    assert not children(proc.pid)
