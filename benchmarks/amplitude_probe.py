"""What a trained model reads its speed from, on the real walks: scale the real walks' inputs and watch the distance.

For each run and each of the four OxIOD handheld walks, the walk's inputs are changed in one way at a time and the
distance the model walks is measured as the ratio of its summed window speeds to the truth's (sum |v^_xy| / sum
|v_xy| over the windows of the walk, at the run's own windowing; 1 = the true distance):

    acc x a      the specific force's deviation from gravity scaled by a (gravity from the walk's own orientation):
                 a steadier or a livelier hand at the same gait
    gyro x g     the angular rate scaled by g (0: the phone does not turn at all)
    turn out of the gyro   the gyro less its world-z rate's 1-s mean (the phone rocks as recorded but does not turn;
                 its orientation still turns)
    acc x 1.5 in turns     the acceleration's deviation scaled by 1.5 where the walk turns faster than 35 deg/s (1-s
                 mean): a livelier hand in the turns only
    lever out    the acceleration of a phone held ahead of the turning axis taken out: -omega^2 r + alpha z x r, r
                 the lever (benchmarks/speed_cues.py's, from the Vicon rig's orientation: 0.21-0.22 m for user 1,
                 0.09-0.10 for user 2) along the phone's forward axis; the synthetic hand-held phone sits on the axis

A model that reads the speed from the gait's timing barely moves with a; one that reads it from the step's amplitude
walks a times as far. Beside each distance, "turn_quotient": the model's median speed in turns (over 45 deg/s) over
its median on straight stretches (under 20 deg/s), 1-s windows classed by the walk as recorded
(benchmarks/turn_slowing.py's), and the walker's own ("walker"): does the model read a slowing in the turns that the
walker does not have, and what takes it away? Diagnosis for issue "Real phones, round two" (docs/real-walks.md): a CKANIO trained on
generator v3 walked 0.4 of OxIOD user 1's distance, and walked further the more the acceleration was scaled up.

    python benchmarks/amplitude_probe.py RUN [RUN ...] [--labels L ...] [--probes NAME ...]
                                                        # about 1.5 min per run on 2 cores (all nine probes)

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
TURN_DEG_S = 35.0
"""Where "acc x 1.5 in turns" scales: the walk's 1-s mean world-z rate over this."""


def _mean_1s(x: np.ndarray, rate_hz: float) -> np.ndarray:
    """The centred 1-s mean of ``x``, over the samples there are at a walk's ends."""
    k = np.ones(max(1, int(round(rate_hz))))
    return np.convolve(x, k, mode="same") / np.convolve(np.ones_like(x), k, mode="same")


def turn_out(seq):
    """``seq`` with its gyro less the 1-s mean of its world-z rate (module doc)."""
    from ckanio.utils.geometry import quat_conj, quat_rotate
    wz = _mean_1s(quat_rotate(seq.q_world_device, seq.gyro)[:, 2], seq.rate_hz)
    return replace(seq, gyro=seq.gyro - quat_rotate(quat_conj(seq.q_world_device), np.stack([0 * wz, 0 * wz, wz], 1)))


def acc_in_turns(seq, a: float = 1.5):
    """``seq`` with its acceleration's deviation from gravity scaled by ``a`` where it turns (module doc)."""
    from ckanio.utils.geometry import quat_rotate
    wz = _mean_1s(quat_rotate(seq.q_world_device, seq.gyro)[:, 2], seq.rate_hz)
    turning = np.abs(np.degrees(wz)) > TURN_DEG_S
    scaled_all = scaled(seq, a, 1.0)
    return replace(seq, acc=np.where(turning[:, None], scaled_all.acc, seq.acc))


def lever_out(seq, lever_m: float, axis: str):
    """``seq`` with the acceleration of its phone ``lever_m`` ahead of the turning axis along device ``axis`` (a
    speed_cues.AXES key) taken out (module doc)."""
    from speed_cues import AXES

    from ckanio.utils.geometry import quat_conj, quat_rotate
    f = quat_rotate(seq.q_world_device, np.broadcast_to(AXES[axis], (seq.n, 3))).copy()
    f[:, 2] = 0.0
    r = lever_m * f / np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-6)
    k = max(1, int(round(0.2 * seq.rate_hz)))  # the turn's rate over 0.2 s: the steps' rocking is not a turn
    wz = np.convolve(quat_rotate(seq.q_world_device, seq.gyro)[:, 2], np.ones(k) / k, mode="same")
    alpha = np.gradient(wz) * seq.rate_hz
    a = -(wz ** 2)[:, None] * r + alpha[:, None] * np.stack([-r[:, 1], r[:, 0], np.zeros(seq.n)], 1)
    return replace(seq, acc=seq.acc - quat_rotate(quat_conj(seq.q_world_device), a))


TRANSFORMS = {**{name: (lambda seq, a=a, g=g: scaled(seq, a, g)) for name, (a, g) in PROBES.items()},
              "turn out of the gyro": turn_out, "acc x 1.5 in turns": acc_in_turns, "lever out": lever_out}
"""Every probe: name -> (seq, what it needs of the walk) -> the changed seq ("lever out" needs lever_m and axis)."""


def scaled(seq, a: float, g: float):
    """``seq`` with its specific force's deviation from gravity scaled by ``a`` and its gyro by ``g``."""
    from ckanio.utils.geometry import GRAVITY_M_S2, quat_conj, quat_rotate
    gravity_device = quat_rotate(quat_conj(seq.q_world_device), np.tile([0.0, 0.0, GRAVITY_M_S2], (seq.n, 1)))
    return replace(seq, acc=gravity_device + a * (seq.acc - gravity_device), gyro=g * seq.gyro)


def distance_and_turns(model, seq, changed, wc) -> tuple[float, dict]:
    """sum |v^_xy| / sum |v_xy| over the windows of ``changed`` (``seq`` with a probe's change), and the model's and
    the walker's turn / straight speed quotients, windows classed by ``seq`` as recorded."""
    from turn_slowing import walker_rows

    from ckanio.data.windows import WindowSet
    from ckanio.eval.predict import predict
    ws = WindowSet([changed], wc)
    v = predict(model, ws)
    ratio = float(np.linalg.norm(v[:, :2], axis=1).sum() / np.linalg.norm(ws.targets[:, :2], axis=1).sum())
    t_window = seq.t[ws.starts + wc.window // 2]
    rows = walker_rows({seq.name: {"t_window": t_window, "v_gt": ws.targets, "v_pred": v}}, {seq.name: seq},
                       {seq.name: float("nan")})
    return ratio, rows.get(seq.name, {})


def probe(run: Path, names: list[str]) -> dict:
    from ckanio.data.dataset import load_dataset
    from ckanio.data.windows import WindowConfig
    from ckanio.storage.run_folder import load_model, read_config
    cfg = read_config(run)
    wc = WindowConfig(**cfg["windows"])
    model = load_model(run).eval()
    walks = load_dataset(f"oxiod:{REAL}", rate_hz=wc.rate_hz)
    if "lever out" in names:  # each walk's lever, measured on the rig's orientation (its positions are the phone's)
        from speed_cues import lever
        levers = {s.name: lever(s) for s in load_dataset(f"oxiod-rig:{REAL}", rate_hz=wc.rate_hz)}
    out = {"trained_on": cfg["data"]["spec"], "model": cfg["model"]["name"] if isinstance(cfg["model"], dict) else cfg["model"],
           "loss": cfg["train"].get("loss", "mse"), "walks": {}, "turn_quotient": {}}
    for s in walks:
        out["walks"][s.name], out["turn_quotient"][s.name] = {}, {}
        # what a probe needs of the walk beyond the walk itself: the lever's length and axis
        extra = {"lever out": {"lever_m": levers[s.name]["lever_m"], "axis": levers[s.name]["forward_axis"]}
                 } if "lever out" in names else {}
        for name in names:
            ratio, turns = distance_and_turns(model, s, TRANSFORMS[name](s, **extra.get(name, {})), wc)
            out["walks"][s.name][name] = ratio
            if turns:
                out["turn_quotient"][s.name][name] = turns["model_quotient"]
                out["turn_quotient"][s.name]["walker"] = turns["true_quotient"]
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--labels", nargs="*", default=None, help="one per run (default: the run folder's name)")
    p.add_argument("--probes", nargs="+", default=list(TRANSFORMS), choices=list(TRANSFORMS), metavar="NAME",
                   help=f"which probes (default all: {', '.join(TRANSFORMS)})")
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
    names = ["as recorded", *(n for n in a.probes if n != "as recorded")]
    res = {"probes": {k: ({"acc_scale": PROBES[k][0], "gyro_scale": PROBES[k][1]} if k in PROBES else
                          {"change": TRANSFORMS[k].__doc__.split("(")[0].strip()}) for k in names}, "runs": {}}
    for label, run in zip(labels, a.runs):
        res["runs"][label] = probe(run, names)
        for w, r in res["runs"][label]["walks"].items():
            q = res["runs"][label]["turn_quotient"][w]
            print(f"{label} {w}: " + ", ".join(f"{k} {x:.2f}" + (f" (turns {q[k]:.2f})" if k in q else "")
                                               for k, x in r.items()) + f"; the walker's turns {q.get('walker', float('nan')):.2f}",
                  flush=True)
    a.out.write_text(json.dumps(stamp(res), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
