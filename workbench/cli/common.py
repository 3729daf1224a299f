"""What several commands share: where runs go by default, the preset choice, and serving the
browser workbench (``view`` and the end of ``demo``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Literal

from ckanio.config.presets import PRESETS

DEFAULT_SESSIONS = Path("sessions")
Preset = Literal[tuple(PRESETS)]  # type: ignore[valid-type]


def run_dir(out: Path | None, model: str) -> Path:
    """``out``, or sessions/<time>-<model>."""
    return out or DEFAULT_SESSIONS / f"{time.strftime('%Y%m%d-%H%M%S')}-{model}"


def serve_viser(runs: list[Path], host: str, port: int, evaluation: str | None = None) -> int:
    """The browser workbench; blocks until Ctrl-C, SIGTERM or SIGHUP, then frees the port (exit 0)."""
    from workbench.shutdown import Shutdown
    from workbench.viewer.app import ViewerApp

    app = ViewerApp(runs, host=host, port=port, evaluation=evaluation)
    try:
        print(f"workbench for {', '.join(map(str, runs))}: {app.url}  "
              f"({len(app.data.labels)} model(s), {len(app.data.sequences)} sequences, loaded in {app.load_seconds:.1f} s; "
              f"Ctrl-C stops it)", flush=True)
        app.serve_forever()
    except (KeyboardInterrupt, Shutdown):
        pass
    finally:
        app.stop()
    return 0
