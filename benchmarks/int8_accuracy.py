"""What int8 costs in accuracy: trained runs' test walks scored through the exact inference copy (fp32) and
through ONNX Runtime's static int8 quantization (calibrated on 512 training windows; ckanio/deploy/quantize.py),
per run the relative change of mean ATE and RTE, and the time of each. Nothing is written into the runs.

    python benchmarks/int8_accuracy.py RUN [RUN ...]   # e.g. the study's synth-mixed cells of seed 0

Goal (the speed issue): |ATE change| <= 1 %; int8 is refused as a default where it is larger.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402

from ckanio.config.experiment import ExperimentConfig  # noqa: E402
from ckanio.data.dataset import DataSpec, load_dataset  # noqa: E402
from ckanio.deploy.backends import Backend  # noqa: E402
from ckanio.deploy.fold import inference_copy  # noqa: E402
from ckanio.deploy.onnx_export import calibration_windows, onnx_bytes  # noqa: E402
from ckanio.deploy.quantize import int8_bytes  # noqa: E402
from ckanio.eval.evaluate import evaluate_model  # noqa: E402
from ckanio.storage.run_folder import CHECKPOINT, load_model, read_config, run_data  # noqa: E402


def score(run: Path) -> dict:
    cfg = read_config(run)
    exp = ExperimentConfig.from_dict(cfg)
    model = load_model(run, CHECKPOINT).eval()
    window = exp.windows.window * exp.windows.history
    seqs = load_dataset(DataSpec.parse(run_data(run, cfg)), names=cfg["data"]["split"]["test"], rate_hz=exp.windows.rate_hz)
    fp32_graph = onnx_bytes(inference_copy(model), window)
    q = int8_bytes(fp32_graph, calibration_windows(run, cfg))
    out = {"run": str(run), "model": cfg["model"]["name"], "walks": len(seqs)}
    for name, runner in (("fp32", Backend(model, "torch", 1024)),
                         ("int8", Backend(model, "onnxruntime-int8", 1024, onnx_model=q, threads=2))):
        t0 = time.perf_counter()
        res = evaluate_model(model, seqs, exp.windows, device="cpu", quiet=True, backend=runner)
        out[name] = {"ate_m": sum(r["metrics"]["ate_m"] for r in res) / len(res),
                     "rte_m": sum(r["metrics"]["rte_m"] for r in res) / len(res),
                     "seconds": time.perf_counter() - t0}
    out["ate_change"] = out["int8"]["ate_m"] / out["fp32"]["ate_m"] - 1
    out["rte_change"] = out["int8"]["rte_m"] / out["fp32"]["rte_m"] - 1
    out["goal_met"] = abs(out["ate_change"]) <= 0.01
    print(f"{out['model']:14s} {out['walks']} walks: ATE fp32 {out['fp32']['ate_m']:.3f} m, int8 {out['int8']['ate_m']:.3f} m "
          f"({out['ate_change']:+.1%}); RTE {out['rte_change']:+.1%}; goal <= 1 % {'met' if out['goal_met'] else 'NOT met'}",
          flush=True)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", type=Path, nargs="+")
    p.add_argument("--out", type=Path, default=Path(__file__).with_name("int8_accuracy.json"))
    a = p.parse_args()
    torch.set_num_threads(2)
    res = {"runs": [score(r) for r in a.runs]}
    a.out.write_text(json.dumps(stamp(res), indent=2) + "\n")


if __name__ == "__main__":
    main()
