"""Rerun recording speed: one hour of 200 Hz trajectories (720,000 poses) into a .rrd.

Builds a run folder around a 1-hour synthetic walk (ground truth from the generator, a
prediction that drifts like a real one), then times: the trajectories alone at full rate (the
goal: <= 3 s), and the whole ``write_recording`` (trajectories, error, PDE, velocity, IMU,
metrics, model curves, EKSA maps) with the default drawing limits and with every frame logged. Prints the figures
and writes benchmarks/recording_speed.json.

    python benchmarks/recording_speed.py [--minutes 60]
"""

from __future__ import annotations

import argparse
import json
import os
import sys as _sys
import tempfile
import time
from pathlib import Path
from pathlib import Path as _Path

import numpy as np
import torch
from fake_runs import make_run

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)


def poses_only(run: Path, out: Path) -> dict:
    """Just the trajectories (what the goal counts), through the recording's own logging code."""
    import rerun as rr

    from workbench import run_view
    from workbench.rerun.recording import APP_ID, _log_trajectory, _Sink

    pred = next(iter(run_view.RunView.load(run).predictions.values()))
    rec = rr.RecordingStream(APP_ID, recording_id="bench", send_properties=False)
    sink = _Sink(rec, rr, {"path": 1 << 62, "series": 1 << 62})
    t0 = time.perf_counter()
    rec.save(out)
    frames = np.arange(len(pred["t"]))
    _log_trajectory(sink, "/walk", "gt", pred["t"], frames, run_view.as_xyz(pred["p_gt"], np.float32), (128, 128, 128))
    _log_trajectory(sink, "/walk", "model", pred["t"], frames, run_view.as_xyz(pred["p_pred"], np.float32), (31, 119, 180))
    rec.flush()
    rec.disconnect()
    return {"seconds": time.perf_counter() - t0, "megabytes": out.stat().st_size / 1e6}


def main(minutes: float = 60.0) -> dict:
    import rerun  # noqa: F401  (imported before timing: its first import alone takes about 1 s)

    from workbench.rerun.recording import write_recording

    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        n = make_run(run, [minutes])
        out = {"poses": n, "minutes": minutes, "torch": torch.__version__, "cpus": os.cpu_count()}
        out["poses_only"] = poses_only(run, Path(tmp) / "poses.rrd")
        print(f"poses only      {n:,} GT + {n:,} predicted poses (points + heading arrows, 3-D and top-down) "
              f"at full rate: {out['poses_only']['seconds']:.2f} s, {out['poses_only']['megabytes']:.1f} MB", flush=True)
        for label, full in (("default_limits", False), ("full_rate", True)):
            rrd = Path(tmp) / f"{label}.rrd"
            t0 = time.perf_counter()
            write_recording([run], rrd, quiet=True, full_rate=full)
            out[label] = {"seconds": time.perf_counter() - t0, "megabytes": rrd.stat().st_size / 1e6}
            print(f"{label:15s} {n:,} poses (GT + prediction, with markers, error, PDE, velocity, IMU): "
                  f"{out[label]['seconds']:.2f} s, {out[label]['megabytes']:.1f} MB", flush=True)
    Path(__file__).with_name("recording_speed.json").write_text(json.dumps(stamp(out), indent=2))
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=60.0)
    main(p.parse_args().minutes)
