"""Rerun recording speed: one hour of 200 Hz trajectories (720,000 poses) into a .rrd.

Builds a run folder around a 1-hour synthetic walk (ground truth from the generator, a
prediction that drifts like a real one), then times ``write_recording`` with every frame logged
(``full_rate=True``, the goal: <= 3 s) and with the default drawing limits. Prints the figures
and writes benchmarks/recording_speed.json.

    python benchmarks/recording_speed.py [--minutes 60]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import torch

from fake_runs import make_run


def main(minutes: float = 60.0) -> dict:
    from workbench.recording import write_recording

    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        n = make_run(run, [minutes])
        out = {"poses": n, "minutes": minutes, "torch": torch.__version__, "cpus": os.cpu_count()}
        for label, full in (("full_rate", True), ("default_limits", False)):
            rrd = Path(tmp) / f"{label}.rrd"
            t0 = time.perf_counter()
            write_recording([run], rrd, quiet=True, full_rate=full)
            out[label] = {"seconds": time.perf_counter() - t0, "megabytes": rrd.stat().st_size / 1e6}
            print(f"{label:15s} {n:,} poses (GT + prediction, with markers, error, PDE, velocity, IMU): "
                  f"{out[label]['seconds']:.2f} s, {out[label]['megabytes']:.1f} MB", flush=True)
    Path(__file__).with_name("recording_speed.json").write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=60.0)
    main(p.parse_args().minutes)
