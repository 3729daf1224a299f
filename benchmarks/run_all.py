"""Every benchmark in one go (about 11 minutes on 2 cores), into benchmarks/results.json.

    python benchmarks/run_all.py [--device cpu|cuda] [--skip-demo]

Runs: attention_scaling (EKSA vs softmax vs exact Pearson kernel), throughput (training,
inference, latency, FLOP/s vs matmul peak, profile, window pipeline), eksa_gap (the finite map
vs exp(rho^2)), recording_speed (1 h into a .rrd), viewer_speed (7 models x 10 walks) and the
end-to-end `workbench demo --no-view` wall time. design_choices.py (12 minutes of training) is
separate.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def demo_wall_time() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "workbench.cli", "demo", "--no-view", "--quiet", "--out",
                            str(Path(tmp) / "demo"), "--data-dir", str(Path(tmp) / "data")],
                           capture_output=True, text=True, cwd=HERE.parent)
        wall = time.perf_counter() - t0
        summary = json.loads((Path(tmp) / "demo" / "metrics.json").read_text()) if r.returncode == 0 else {}
    print(f"workbench demo --no-view (fresh data): {wall:.0f} s", flush=True)
    return {"wall_seconds": wall, "returncode": r.returncode, "mean": summary.get("mean"),
            "baselines": summary.get("baselines")}


def main(device: str = "cpu", skip_demo: bool = False) -> dict:
    import torch

    import attention_scaling
    import eksa_gap
    import recording_speed
    import throughput
    import viewer_speed

    t0 = time.perf_counter()
    results = {"machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "device": device,
                           "torch": torch.__version__, "python": platform.python_version()}}
    results["attention_scaling"] = attention_scaling.main(device)
    results["throughput"] = throughput.main(device)
    demo_runs = sorted((HERE.parent / "sessions").glob("*/checkpoint.pt"))
    results["eksa_gap"] = eksa_gap.main(demo_runs[-1].parent if demo_runs else None)
    results["recording_speed"] = recording_speed.main()
    results["viewer_speed"] = viewer_speed.main()
    if not skip_demo:
        results["demo"] = demo_wall_time()
    results["total_seconds"] = time.perf_counter() - t0
    (HERE / "results.json").write_text(json.dumps(results, indent=2, default=str))
    print(f"all benchmarks: {results['total_seconds']:.0f} s -> {HERE / 'results.json'}")
    return results


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--skip-demo", action="store_true")
    a = p.parse_args()
    main(a.device, a.skip_demo)
