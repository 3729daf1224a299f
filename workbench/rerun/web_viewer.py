"""Serve a recording with the Rerun viewer bundled in rerun-sdk, and stop every process it started.

The ``rerun`` console script is a Python wrapper; signalling it would orphan the real binary,
so we start the binary itself (it sits next to the ``rerun_cli`` package) in its own process
group and kill the whole group; PR_SET_PDEATHSIG kills it too if the workbench is SIGKILLed. Ports are picked free and bound to 127.0.0.1 by default.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path
from urllib.parse import quote

from ckanio.utils.errors import CkanioError
from workbench.shutdown import Shutdown, child_preexec


def rerun_binary() -> Path:
    import rerun_cli

    path = Path(rerun_cli.__file__).with_name("rerun")
    if not path.is_file():
        raise CkanioError(f"{path}: the Rerun viewer binary is missing from rerun-sdk")
    return path


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket() as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


class RerunWebViewer:
    """``with RerunWebViewer(rrd) as v: print(v.url)`` serves until the block ends."""

    def __init__(self, rrd: Path, host: str = "127.0.0.1", web_port: int = 0, grpc_port: int = 0) -> None:
        self.rrd, self.host = Path(rrd), host
        self.web_port = web_port or free_port(host)
        self.grpc_port = grpc_port or free_port(host)
        while self.grpc_port == self.web_port:
            self.grpc_port = free_port(host)
        self.proc: subprocess.Popen | None = None
        self._stderr = None  # the binary's stderr: an unnamed temporary file (a pipe nobody reads would fill up)

    @property
    def grpc_url(self) -> str:
        return f"rerun+http://{self.host}:{self.grpc_port}/proxy"

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.web_port}/?url={quote(self.grpc_url, safe='')}"

    def _command(self) -> list[str]:
        if not self.rrd.is_file():
            raise CkanioError(f"{self.rrd}: recording does not exist (run `workbench record` first)")
        return [*self._serve_args(), str(self.rrd)]

    def _serve_args(self) -> list[str]:
        return [str(rerun_binary()), "--web-viewer", "--bind", self.host, "--web-viewer-port", str(self.web_port),
                "--port", str(self.grpc_port)]

    def start(self, timeout_s: float = 30.0):
        cmd = self._command()
        env = {**os.environ, "BROWSER": "true"}  # never open a browser from here
        self._stderr = tempfile.TemporaryFile()  # gone when closed; never blocks the viewer however much it says
        self.proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=self._stderr,
                                     preexec_fn=child_preexec)  # own group; dies with us, even on SIGKILL
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                err = self.stderr_tail()
                self.stop()
                raise CkanioError(f"rerun viewer exited: {err[-1] if err else 'exit code ' + str(self.proc_returncode)}")
            try:
                for port in self._ports_to_wait_for():
                    with socket.create_connection((self.host, port), timeout=0.5):
                        pass
                return self
            except OSError:
                time.sleep(0.2)
        self.stop()
        raise CkanioError(f"rerun web viewer did not listen on {self.host}:{self.web_port} within {timeout_s:.0f} s")

    def _ports_to_wait_for(self) -> tuple[int, ...]:
        return (self.web_port,)

    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stderr_tail(self, n: int = 5) -> list[str]:
        """The last ``n`` lines the viewer wrote to stderr."""
        if self._stderr is None:
            return []
        self._stderr.flush()
        self._stderr.seek(max(0, self._stderr.seek(0, 2) - 8192))
        return self._stderr.read().decode(errors="replace").strip().splitlines()[-n:]

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(timeout=5)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.proc.wait(timeout=5)
        self.proc_returncode = self.proc.returncode if self.proc else None
        self.proc = None
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    def __enter__(self) -> "RerunWebViewer":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


class LiveWebViewer(RerunWebViewer):
    """The bundled web viewer with an empty gRPC server that a live RecordingStream connects to."""

    def __init__(self, host: str = "127.0.0.1") -> None:
        super().__init__(Path("-"), host)

    def _command(self) -> list[str]:
        return self._serve_args()  # no recording: the stream arrives over gRPC

    def _ports_to_wait_for(self) -> tuple[int, ...]:
        return (self.grpc_port, self.web_port)


def open_native(rrd: Path) -> int:
    """Open the desktop viewer where a display exists; blocks until it closes."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise CkanioError("no display for the native viewer (DISPLAY is unset); use `workbench view RUN --rerun`")
    proc = subprocess.Popen([str(rerun_binary()), "--port", str(free_port()), str(rrd)], preexec_fn=child_preexec)
    try:
        return proc.wait()
    except (KeyboardInterrupt, Shutdown) as e:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=5)
        return 130 if isinstance(e, KeyboardInterrupt) else 0
