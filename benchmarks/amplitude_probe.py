"""What a trained model reads its speed from, on the real walks: scale the real walks' inputs and watch the distance.

For each run and each of the four OxIOD handheld walks, the walk's inputs are changed in one way at a time and the
distance the model walks is measured as the ratio of its summed window speeds to the truth's (sum |v^_xy| / sum
|v_xy| over the windows of the walk, at the run's own windowing; 1 = the true distance):

    acc x a      the specific force's deviation from gravity scaled by a (gravity from the walk's own orientation):
                 a steadier or a livelier hand at the same gait
    gyro x g     the angular rate scaled by g (0: the phone does not turn at all)

A model that reads the speed from the gait's timing barely moves with a; one that reads it from the step's amplitude
walks a times as far. Diagnosis for issue "Real phones, round two" (docs/real-walks.md): a CKANIO trained on
generator v3 walked 0.4 of OxIOD user 1's distance, and walked further the more the acceleration was scaled up.

    python benchmarks/amplitude_probe.py RUN [RUN ...] [--labels L ...]     # about 1.5 min per run on 2 cores

Writes benchmarks/amplitude_probe.json. Needs ../shared/data/oxiod_handheld.
"""

from __future__ import annotations

import argparse
import json
import sys
import sys as _sys
from dataclasses import replace
from pathlib import Path
from pathlib import Path as _Path

import numpy as np

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"
PROBES = {"as recorded": (1.0, 1.0), "acc x 0.5": (0.5, 1.0), "acc x 1.5": (1.5, 1.0), "acc x 2": (2.0, 1.0),
          "gyro x 0": (1.0, 0.0), "gyro x 0.5": (1.0, 0.5), "gyro x 2": (1.0, 2.0)}
"""name -> (a, g): the scale of the acceleration's deviation from gravity and of the angular rate."""


def scaled(seq, a: float, g: float):
    """``seq`` with its specific force's deviation from gravity scaled by ``a`` and its gyro by ``g``."""
    from ckanio.utils.geometry import GRAVITY_M_S2, quat_conj, quat_rotate
    gravity_device = quat_rotate(quat_conj(seq.q_world_device), np.tile([0.0, 0.0, GRAVITY_M_S2], (seq.n, 1)))
    return replace(seq, acc=gravity_device + a * (seq.acc - gravity_device), gyro=g * seq.gyro)


def distance_ratio(model, seq, wc) -> float:
    """sum |v^_xy| / sum |v_xy| over the windows of ``seq``."""
    from ckanio.data.windows import WindowSet
    from ckanio.eval.predict import predict
    ws = WindowSet([seq], wc)
    v = predict(model, ws)
    return float(np.linalg.norm(v[:, :2], axis=1).sum() / np.linalg.norm(ws.targets[:, :2], axis=1).sum())


def probe(run: Path) -> dict:
    from ckanio.data.dataset import load_dataset
    from ckanio.data.windows import WindowConfig
    from ckanio.storage.run_folder import load_model, read_config
    cfg = read_config(run)
    wc = WindowConfig(**cfg["windows"])
    model = load_model(run).eval()
    walks = load_dataset(f"oxiod:{REAL}", rate_hz=wc.rate_hz)
    return {"trained_on": cfg["data"]["spec"], "model": cfg["model"]["name"] if isinstance(cfg["model"], dict) else cfg["model"],
            "loss": cfg["train"].get("loss", "mse"),
            "walks": {s.name: {name: distance_ratio(model, scaled(s, a, g), wc) for name, (a, g) in PROBES.items()}
                      for s in walks}}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--labels", nargs="*", default=None, help="one per run (default: the run folder's name)")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "amplitude_probe.json")
    a = p.parse_args()
    if not REAL.is_dir():
        print(f"{REAL}: not found (the four OxIOD walks); nothing was run", file=sys.stderr)
        return 2
    labels = a.labels or [r.name for r in a.runs]
    if len(labels) != len(a.runs):
        print("--labels: one label per run", file=sys.stderr)
        return 2
    import torch
    torch.set_num_threads(2)
    res = {"probes": {k: {"acc_scale": v[0], "gyro_scale": v[1]} for k, v in PROBES.items()}, "runs": {}}
    for label, run in zip(labels, a.runs):
        res["runs"][label] = probe(run)
        for w, r in res["runs"][label]["walks"].items():
            print(f"{label} {w}: " + ", ".join(f"{k} {x:.2f}" for k, x in r.items()), flush=True)
    a.out.write_text(json.dumps(stamp(res), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
