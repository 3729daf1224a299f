"""The Viser server behind ``workbench view``: one ViewerData for everyone, one
WorkbenchSession (GUI + scene) per browser tab, created when the tab connects."""

from __future__ import annotations

import threading
import time
from pathlib import Path

from workbench.viewer.data import ViewerData
from workbench.viewer.session import WorkbenchSession


class ViewerApp:
    def __init__(self, run_paths: list[Path], host: str = "127.0.0.1", port: int = 0,
                 evaluation: str | None = None) -> None:
        import viser

        t0 = time.monotonic()
        self.data = ViewerData(run_paths, evaluation)
        self.load_seconds = time.monotonic() - t0
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.sessions: dict[int, WorkbenchSession] = {}
        self._lock = threading.Lock()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    def _connect(self, client) -> None:
        session = WorkbenchSession(self.data, client.gui, client.scene, camera=client.camera)
        with self._lock:
            self.sessions[client.client_id] = session

    def _disconnect(self, client) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session:
            session.close()

    def stop(self) -> None:
        """Close every session and the server; safe to call twice."""
        if getattr(self, "_stopped", False):
            return
        self._stopped = True
        for session in list(self.sessions.values()):
            session.close()
        self.server.stop()

    def serve_forever(self) -> None:
        """Block until Ctrl-C, SIGTERM or SIGHUP, then stop the server (the port is freed at once)."""
        from workbench.shutdown import Shutdown
        try:
            while True:
                time.sleep(0.5)
        except (KeyboardInterrupt, Shutdown):
            pass
        finally:
            self.stop()
