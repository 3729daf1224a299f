"""`workbench analyze` on a 7-model x 10-walk matrix column: goal <= 10 s on 2 cores.

    python benchmarks/analyze_speed.py [--column sessions/_study_converged/seed0/synth-mixed]

The column's runs (real ones: a study's) are copied into a temporary folder and, when
there are fewer than 7, completed with copies whose predictions are the first run's rotated by a
few degrees and scaled (the same walks and shapes). Timed: reading, the analysis and the report,
in-process (best of 3), and the whole command (`python -m workbench analyze`, once, imports
included). Writes analyze_speed.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import sys as _sys
import tempfile
import time
from pathlib import Path
from pathlib import Path as _Path

import h5py
import numpy as np

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
GOAL_S = 10.0


def column_of_seven(src: Path, dst: Path) -> list[Path]:
    runs = sorted(p for p in src.iterdir() if (p / "predictions.h5").is_file())[:7]
    if not runs:
        raise SystemExit(f"{src} holds no runs (pass --column: a matrix column of finished runs, e.g. one of benchmarks/study_converged.py)")
    out = [Path(shutil.copytree(r, dst / r.name)) for r in runs]
    for i in range(7 - len(out)):
        copy = Path(shutil.copytree(runs[0], dst / f"{runs[0].name}-perturbed{i}"))
        a, s = np.radians(2.0 * (i + 1)), 1.0 - 0.03 * (i + 1)
        with h5py.File(copy / "predictions.h5", "r+") as f:
            for g in f.values():
                v = g["v_pred"][()]
                g["v_pred"][:, 0], g["v_pred"][:, 1] = (s * (np.cos(a) * v[:, 0] - np.sin(a) * v[:, 1]),
                                                        s * (np.sin(a) * v[:, 0] + np.cos(a) * v[:, 1]))
        out.append(copy)
    return out


def main(column: Path) -> dict:
    from ckanio.explain.analysis import analyze
    from workbench.reports.drift_report import write_report

    with tempfile.TemporaryDirectory(prefix="ckanio-analyze-") as tmp:
        col = Path(tmp) / "column"
        col.mkdir()
        runs = column_of_seven(column, col)
        times = []
        for k in range(3):
            t0 = time.perf_counter()
            a = analyze(runs)
            (Path(tmp) / f"out{k}").mkdir()
            write_report(a, Path(tmp) / f"out{k}")
            times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "workbench", "analyze", str(col), "--out", str(Path(tmp) / "cli")],
                           cwd=ROOT, capture_output=True, text=True)
        cli = time.perf_counter() - t0
        assert r.returncode == 0, r.stderr
        res = {"column": str(column), "models": len(runs), "walks": int(a.walks["walk"].nunique()),
               "windows": int(len(a.windows)), "in_process_best_s": min(times), "in_process_all_s": times,
               "command_s": cli, "goal_s": GOAL_S, "met": cli <= GOAL_S, "cpu_count": os.cpu_count()}
    (HERE / "analyze_speed.json").write_text(json.dumps(stamp(res), indent=2) + "\n")
    print(f"analyze: {res['models']} models x {res['walks']} walks ({res['windows']:,} windows): in-process best "
          f"{res['in_process_best_s']:.2f} s, the command {cli:.2f} s (goal <= {GOAL_S:.0f} s: "
          f"{'met' if res['met'] else 'NOT met'})")
    return res


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--column", type=Path, default=ROOT / "sessions" / "_study_converged" / "seed0" / "synth-mixed")
    main(p.parse_args().column)
