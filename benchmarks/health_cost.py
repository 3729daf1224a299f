"""What the training-health record costs (ckanio/explain/health.py): an armed step (eager, hooks, one convolution per
Chebyshev order of every KAN layer, gradient and weight norms) against a plain eager step, interleaved round by
round, for CKANIO at its defaults and RoNIN ResNet at the study's batch (128); the overhead at the default
``health_every`` = 25 is (armed - plain) / (25 plain). Also the bytes one record adds to RUN/health.h5.

    python benchmarks/health_cost.py [--rounds 8] [--batch 128]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import torch

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))
from machine import stamp  # noqa: E402

from ckanio.config.train import TrainConfig  # noqa: E402
from ckanio.engine.trainer import StepLoss, _step  # noqa: E402
from ckanio.explain.health import HealthRecorder  # noqa: E402
from ckanio.models import create_model  # noqa: E402


def measure(name: str, rounds: int, batch: int) -> dict:
    torch.manual_seed(0)
    model = create_model(name, in_channels=6, out_dim=2, window=200)
    step, opt = StepLoss(model), torch.optim.Adam(model.parameters(), 1e-3)
    x, y = torch.randn(batch, 6, 200), torch.randn(batch, 2)
    tmp = Path(tempfile.mkdtemp())
    rec = HealthRecorder(model, TrainConfig.health_every, tmp, 1)
    plain, armed = [], []
    for r in range(rounds + 1):
        t0 = time.perf_counter()
        _step(step, opt, x, y, False)
        t1 = time.perf_counter()
        rec.arm(r + 1, model, y)
        _step(step, opt, x, y, False, health=rec)
        rec.disarm()
        t2 = time.perf_counter()
        if r:  # the first round warms up
            plain.append(t1 - t0)
            armed.append(t2 - t1)
    rec.write()
    size = (tmp / "health.h5").stat().st_size
    p, a = sorted(plain)[len(plain) // 2], sorted(armed)[len(armed) // 2]
    every = TrainConfig.health_every
    return {"model": name, "plain_step_s": p, "armed_step_s": a, "armed_over_plain": a / p,
            "overhead_at_default_every": (a - p) / (every * p), "health_every": every, "layers": len(rec.layers),
            "bytes_per_record": size / len(rec.rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--batch", type=int, default=128)
    args = ap.parse_args()
    res = stamp({"date": time.strftime("%Y-%m-%d"), "batch": args.batch, "rounds": args.rounds})
    res["models"] = [measure(m, args.rounds, args.batch) for m in ("ckanio", "ronin-resnet")]
    for m in res["models"]:
        print(f"{m['model']}: plain step {m['plain_step_s'] * 1e3:.0f} ms, armed {m['armed_step_s'] * 1e3:.0f} ms "
              f"(x{m['armed_over_plain']:.2f}); at every {m['health_every']} steps: +{100 * m['overhead_at_default_every']:.1f} % "
              f"of training time; {m['layers']} layers, {m['bytes_per_record'] / 1e3:.1f} KB per record", flush=True)
    (HERE / "health_cost.json").write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
