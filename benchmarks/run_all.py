"""Every benchmark in one go (about 20 minutes on 2 cores), into benchmarks/results.json.

    python benchmarks/run_all.py [--device cpu|cuda] [--skip-demo] [--only NAME ...]

Runs: attention_scaling (EKSA, compiled EKSA, softmax, exact Pearson kernel), throughput
(training, inference, latency, FLOP/s vs matmul peak, profile, window pipeline), compile_payoff
(eager vs torch.compile, training and inference, compile time, share of the matmul peak),
inference (1 h of IMU per backend, streaming latency, the speed goals), eksa_gap (the finite map
vs exp(rho^2)), recording_speed (1 h into a .rrd), viewer_speed (7 models x 10 walks) and the
end-to-end `workbench demo --no-view` wall time. ``--only`` runs some of them and merges their
figures into the existing results.json. design_choices.py (12 minutes of training) is separate.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import sys as _sys
import tempfile
import time
from pathlib import Path
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def demo_wall_time() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "workbench.cli", "demo", "--no-view", "--quiet", "--out",
                            str(Path(tmp) / "demo"), "--data", f"synthetic:{Path(tmp) / 'data'}"],
                           capture_output=True, text=True, cwd=HERE.parent)
        wall = time.perf_counter() - t0
        summary = json.loads((Path(tmp) / "demo" / "metrics.json").read_text()) if r.returncode == 0 else {}
    print(f"workbench demo --no-view (fresh data): {wall:.0f} s", flush=True)
    return {"wall_seconds": wall, "returncode": r.returncode, "mean": summary.get("mean"),
            "baselines": summary.get("baselines")}


NAMES = ("attention_scaling", "throughput", "compile_payoff", "inference", "eksa_gap", "recording_speed",
         "viewer_speed", "demo")


def run_one(name: str, device: str):
    import attention_scaling
    import compile_payoff
    import eksa_gap
    import inference
    import recording_speed
    import throughput
    import viewer_speed

    if name == "attention_scaling":
        return attention_scaling.main(device)
    if name == "throughput":
        return throughput.main(device)
    if name == "compile_payoff":
        return compile_payoff.main(["ckanio", "ronin-resnet"], 12, HERE / "compile_payoff.json")
    if name == "inference":
        return inference.main(["ckanio", "ronin-resnet"], 72_000, HERE / "inference.json")
    if name == "eksa_gap":
        demo_runs = sorted((HERE.parent / "sessions").glob("*/checkpoint.pt"))
        return eksa_gap.main(demo_runs[-1].parent if demo_runs else None)
    if name == "recording_speed":
        return recording_speed.main()
    if name == "viewer_speed":
        return viewer_speed.main()
    return demo_wall_time()


def main(device: str = "cpu", skip_demo: bool = False, only: list[str] | None = None) -> dict:
    import torch

    t0 = time.perf_counter()
    path = HERE / "results.json"
    results = json.loads(path.read_text()) if only and path.is_file() else {}
    results["machine"] = {"platform": platform.platform(), "cpus": os.cpu_count(), "device": device,
                          "torch": torch.__version__, "python": platform.python_version()}
    for name in only or NAMES:
        if name == "demo" and skip_demo:
            continue
        results[name] = run_one(name, device)
    results["total_seconds" if not only else "last_partial_seconds"] = time.perf_counter() - t0
    (HERE / "results.json").write_text(json.dumps(stamp(results), indent=2, default=str))
    print(f"all benchmarks: {results['total_seconds']:.0f} s -> {HERE / 'results.json'}")
    return results


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--skip-demo", action="store_true")
    p.add_argument("--only", nargs="+", choices=NAMES, help="run these and merge them into results.json")
    a = p.parse_args()
    main(a.device, a.skip_demo, a.only)
