"""Where the distance goes: the speed is read, the heading's uncertainty shrinks it. Two measurements on generator v4's
worlds (the demo's mixed placements, and the phone in the hand only), each against the four real OxIOD walks:

A. How much of the hand-held speed is in a window's signals, by how much of the walk a reader sees: PDR's unit speed
   f A (step frequency times Weinberg's amplitude, ckanio/models/pdr.py) over 1, 2, 4 or 8 s of context, its
   correlation with the true speed over the walking windows (true speed > 0.5 m/s) of the hand-only world's training
   and test walks. Nothing is trained: K scales f A and leaves the correlation as it is.
B. The same CKANIO (the defaults, 1-s windows) at the demo's budget (4 x 10,000 windows, batch 128, Adam lr 1e-3
   cosine, yaw augmentation, seed 0) trained three ways in a plain loop: on the velocity vector by MSE (the model as
   published), on the scalar speed |v| by MSE (one output; a probe, not an estimator: it has no heading), and with the
   polar head (ckanio/models/polar.py) under the speed-and-heading loss. Per world and way: on the synthetic test
   walks the distance ratio sum |v^| / sum |v| and the speed correlation over the walking windows; on each real walk
   the distance ratio over all windows.

    python benchmarks/heading_probe.py [--worlds v4 v4-handheld] [--work sessions/_heading_probe]
                                       [--out benchmarks/heading_probe.json]

The worlds are sim_to_real's (30 walks of 120 s, seed 0, the 8:1:1 split of seed 0); about a minute per world and way,
8 minutes in all on 2 cores (2026-12-18). Needs ../shared/data/oxiod_handheld (exits 2 without it).
"""

from __future__ import annotations

import argparse
import json
import sys
import sys as _sys
import time
from pathlib import Path
from pathlib import Path as _Path

import numpy as np

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)
from sim_to_real import REAL, REAL_RECORDED, matmul_peak_gflops, world_config  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
WAYS = ("vector-mse", "speed-mse", "polar-speed-heading")
CONTEXTS = (1, 2, 4, 8)
WALKING_M_S = 0.5


def world_walks(work: Path, world: str) -> tuple[list, list]:
    """The world's training and test walks (sim_to_real's world, the run plan's split of seed 0)."""
    from ckanio.data.dataset import load_dataset
    from ckanio.data.synthetic.generate import write_dataset
    from ckanio.data.windows import split_sequences
    data = work / f"synthetic-{world}"
    write_dataset(data, 30, 0, world_config(world))
    walks = load_dataset(f"synthetic:{data}", rate_hz=200.0)
    split = split_sequences([w.name for w in walks], 0)
    return [w for w in walks if w.name in split["train"]], [w for w in walks if w.name in split["test"]]


def ratio_corr(pred: np.ndarray, true: np.ndarray) -> dict:
    walking = true > WALKING_M_S
    return {"distance_ratio": float(pred[walking].sum() / true[walking].sum()),
            "speed_corr": float(np.corrcoef(pred[walking], true[walking])[0, 1]), "windows": int(walking.sum())}


def pdr_context(train: list, test: list) -> dict:
    """A: corr(f A, |v|) over the walking windows by seconds of context."""
    import torch

    from ckanio.data.windows import WindowConfig, WindowSet
    from ckanio.models.pdr import PDR
    out = {}
    for h in CONTEXTS:
        cfg = WindowConfig(window=200, rate_hz=200.0, stride=10, forward_axis=True, history=h)
        row = {}
        for part, walks in (("train", train), ("test", test)):
            us, gs = [], []
            for w in walks:
                ws = WindowSet([w], cfg)
                x, y = ws.gather(np.arange(len(ws)))
                with torch.no_grad():
                    us.append(PDR(window=200, context_windows=h).unit_speed(x)[0].numpy())
                gs.append(np.linalg.norm(y.numpy(), axis=1))
            row[part] = ratio_corr(np.concatenate(us), np.concatenate(gs))["speed_corr"]
        out[f"{h}s"] = row
    return out


def train_way(way: str, train: list, epochs: int = 4, windows: int = 10_000, seed: int = 0):
    """B: CKANIO trained one way (module doc); returns the model and the seconds it took."""
    import torch

    from ckanio.data.windows import WindowConfig, WindowSet
    from ckanio.engine.trainer import speed_heading_loss
    from ckanio.models import create_model
    torch.manual_seed(seed)
    ws = WindowSet(train, WindowConfig(window=200, rate_hz=200.0, stride=10))
    args = {"out_dim": 1} if way == "speed-mse" else {"head": "polar"} if way.startswith("polar") else {}
    model = create_model("ckanio", **{"in_channels": 6, "out_dim": 2, "window": 200, **args})
    model.set_input_stats(*ws.channel_stats())
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    steps = epochs * -(-windows // 128)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps, eta_min=1e-5)
    rng, t0 = np.random.default_rng(seed), time.monotonic()
    for epoch in range(epochs):
        model.train()
        for x, y in ws.batches(128, rng, augment=True, limit=windows):
            pred = model(x)
            if way == "speed-mse":
                loss = ((pred - y.norm(dim=1, keepdim=True)) ** 2).mean()
            elif way.startswith("polar"):
                loss = speed_heading_loss(pred, y)
            else:
                loss = ((pred - y) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
        print(f"  {way}: epoch {epoch + 1}/{epochs}, {time.monotonic() - t0:.0f} s", flush=True)
    return model.eval(), time.monotonic() - t0


def speeds(model, walks: list) -> tuple[np.ndarray, np.ndarray]:
    """(predicted, true) speed of every window of ``walks``: |v^| (or the one output) and |v|."""
    import torch

    from ckanio.data.windows import WindowConfig, WindowSet
    ws = WindowSet(walks, WindowConfig(window=200, rate_hz=200.0, stride=10))
    ps, gs = [], []
    with torch.no_grad():
        for x, y in ws.batches(1024):
            p = model(x)
            ps.append(p.norm(dim=1).numpy() if p.shape[1] > 1 else p[:, 0].numpy())
            gs.append(y.norm(dim=1).numpy())
    return np.concatenate(ps), np.concatenate(gs)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", nargs="+", default=["v4", "v4-handheld"])
    p.add_argument("--work", type=Path, default=ROOT / "sessions" / "_heading_probe")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "heading_probe.json")
    a = p.parse_args()
    if not REAL.is_dir():
        print(f"{REAL}: not found (the four OxIOD walks); nothing was run", file=sys.stderr)
        return 2
    try:
        for world in a.worlds:
            world_config(world)
    except ValueError as e:
        print(e, file=sys.stderr)
        return 2
    from ckanio.data.dataset import load_dataset
    peak, t0 = matmul_peak_gflops(), time.monotonic()
    real = load_dataset(f"oxiod:{REAL}", rate_hz=200.0)
    out = {"date": time.strftime("%Y-%m-%d"), "matmul_peak_gflops": round(peak, 1), "real_walks": REAL_RECORDED,
           "budget": {"epochs": 4, "windows_per_epoch": 10_000, "batch": 128, "lr": 1e-3, "seed": 0}, "worlds": {}}
    for world in a.worlds:
        train, test = world_walks(a.work, world)
        row = {"pdr_context_speed_corr": pdr_context(train, test)} if world.endswith("handheld") else {}
        for way in WAYS:
            model, seconds = train_way(way, train)
            r = {"synthetic_test": ratio_corr(*speeds(model, test)), "seconds": round(seconds)}
            for walk in real:
                pred, true = speeds(model, [walk])
                r[walk.name] = float(pred.sum() / true.sum())
            row[way] = r
            print(f"{world} {way}: " + json.dumps(r), flush=True)
        out["worlds"][world] = row
    out["seconds"] = round(time.monotonic() - t0)
    out["matmul_peak_gflops_after"] = round(matmul_peak_gflops(), 1)
    a.out.write_text(json.dumps(stamp(out), indent=1))
    print(json.dumps(out["worlds"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
