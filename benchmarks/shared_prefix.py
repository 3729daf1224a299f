"""CKANIO's first stages once per walk against once per window (ckanio/deploy/shared_prefix.py), the step alone: the
torch backend's inference copy on the same windows both ways, rounds interleaved (this machine drifts within minutes).

The windows are those of ``workbench infer``'s defaults (200 samples every 10) on 6 synthetic walks of 2 min
(generator v2, seed 0; the weights of an untrained CKANIO: the speed does not depend on them). Both ways run in
chunks of 256 windows (ckanio/deploy/backends.py, TORCH_CHUNK); "shared" includes the walk's own prefix and each
window's border slices. Also checks that the two agree. Writes benchmarks/shared_prefix.json.

    python benchmarks/shared_prefix.py [--rounds 5] [--walks 6]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)


def main(argv=None) -> dict:
    from ckanio.data.dataset import load_dataset
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    from ckanio.data.windows import WindowConfig, WindowSet
    from ckanio.deploy.backends import Backend
    from ckanio.deploy.shared_prefix import plan_prefix
    from ckanio.models.registry import create_model

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--walks", type=int, default=6)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_suffix(".json"))
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="shared_prefix_") as tmp:
        data = write_dataset(Path(tmp) / "walks", args.walks, 0, SynthConfig.of(2, duration_s=120.0))
        ws = WindowSet(load_dataset(f"synthetic:{data}"), WindowConfig())
    x, _ = ws.gather(np.arange(len(ws)))
    torch.manual_seed(0)
    model = create_model("ckanio", in_channels=6, out_dim=2, window=200).eval()
    shared, per_window = Backend(model, "torch"), Backend(model, "torch", share_prefix=False)
    runs = {"shared": lambda: shared.predict_windows(ws), "per window": lambda: per_window(x)}
    diff = float((runs["shared"]() - runs["per window"]()).abs().max())
    seconds = {k: [] for k in runs}
    for r in range(args.rounds):
        for k, f in runs.items():
            t0 = time.perf_counter()
            f()
            seconds[k].append(time.perf_counter() - t0)
        print(f"round {r}: " + ", ".join(f"{k} {v[-1]:.2f} s" for k, v in seconds.items()), flush=True)
    result = stamp({"windows": len(ws), "walks": args.walks, "rounds": args.rounds,
                    "plan": plan_prefix(shared.model, 200, 10).__dict__, "max_abs_difference_m_s": diff})
    for k, v in seconds.items():
        result[k] = {"seconds": statistics.median(v), "seconds_all": v, "windows_per_s": len(ws) / statistics.median(v)}
    result["speedup"] = result["per window"]["seconds"] / result["shared"]["seconds"]
    print(f"{len(ws)} windows: shared {result['shared']['windows_per_s']:.0f} windows/s, per window "
          f"{result['per window']['windows_per_s']:.0f}: x{result['speedup']:.2f}; max difference {diff:.1e} m/s")
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
