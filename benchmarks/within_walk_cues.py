"""What a walker's speed follows within one walk: the step's amplitude or the cadence, real walks against a world.

benchmarks/speed_cues.py places each real walk's cadence and amplitude among the synthetic walkers' at its speed
(between walkers). This reads the cues inside a walk: each walk is cut into blocks of BLOCK_S seconds (synthetic
walks per placement, a block that spans a placement change left out), and per block, from the world-frame specific
force a_w (ImuSequence.features) less its block mean d:

    speed_m_s        the block's mean true horizontal speed (blocks slower than MIN_SPEED_M_S left out: stops)
    vertical_m_s2    std of d_z: the step's bounce
    horizontal_m_s2  RMS of |d_xy|: the hand's sway, the turns' centripetal part
    amplitude_m_s2   RMS of |d| over the three axes (what ckanio/models/amplitude.py scales a window by)
    cadence_hz       the frequency of d_z's largest periodogram peak in 1.0-2.6 Hz (Hann window, zero-padded to
                     NFFT_S: 0.05-Hz bins)
    turn_deg_s       |mean world-z gyro| over the block

and over a walk's (or a placement segment's) blocks, the Pearson correlation of the speed with each cue. A cue whose
correlation is high inside a walk can be read as that walker speeds up and slows down; a cue the walker keeps while
changing speed (user 2's cadence) cannot. ``vertical_log_slope`` and ``horizontal_log_slope`` (per m/s): the
least-squares slope of log(cue / its mean over the blocks) on the block speed less its mean, how much a cue changes
with the speed inside the walk, whatever the hand's scale (round fifteen: the bounce's slope is the same sign for
every walker, the horizontal's is not); ``horizontal_turn_log_slope``: the horizontal's on the turn rate, per 10 deg/s
(does the hand sway more in the turns?). ``horizontal_vs_turn``: the horizontal RMS's correlation with the turn rate
(does the phone's horizontal acceleration rise in the turns, whatever the speed?). The world's figure is the median over its placement segments of at least
MIN_BLOCKS blocks, per placement.

    python benchmarks/within_walk_cues.py [--version 6] [--walks 30] [--block-s 5]      # about 30 s, 2 cores

Writes benchmarks/within_walk_cues.json. Needs ../shared/data/oxiod_handheld.
"""

from __future__ import annotations

import argparse
import json
import sys
import sys as _sys
from pathlib import Path
from pathlib import Path as _Path

import numpy as np

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"
BLOCK_S = 5.0
MIN_SPEED_M_S = 0.3
MIN_BLOCKS = 4
NFFT_S = 20.0
CUES = ("vertical_m_s2", "horizontal_m_s2", "amplitude_m_s2", "cadence_hz")
SLOPES = ("vertical_log_slope", "horizontal_log_slope", "horizontal_turn_log_slope")


def block_rows(seq, block_s: float = BLOCK_S) -> list[dict]:
    """One row per whole block of ``seq`` at one placement that moves (module doc): its placement and figures."""
    from ckanio.data.gait import placement_labels
    rate = seq.rate_hz
    n = int(round(block_s * rate))
    feats = seq.features().astype(np.float64)
    acc = feats[:, 3:6]
    speed = np.linalg.norm(np.gradient(seq.p_world[:, :2], seq.t, axis=0), axis=1)
    labels = placement_labels(seq, seq.t)
    nfft = max(n, int(NFFT_S * rate))
    freqs = np.fft.rfftfreq(nfft, 1.0 / rate)
    band = (freqs >= 1.0) & (freqs <= 2.6)
    rows = []
    for i in range(seq.n // n):
        sl = slice(i * n, (i + 1) * n)
        if len(set(labels[sl])) > 1 or speed[sl].mean() < MIN_SPEED_M_S:
            continue
        d = acc[sl] - acc[sl].mean(axis=0)
        power = np.abs(np.fft.rfft(d[:, 2] * np.hanning(n), n=nfft)) ** 2
        rows.append({"placement": str(labels[sl][0]), "speed_m_s": float(speed[sl].mean()),
                     "vertical_m_s2": float(d[:, 2].std()),
                     "horizontal_m_s2": float(np.sqrt(np.mean(np.sum(d[:, :2] ** 2, axis=1)))),
                     "amplitude_m_s2": float(np.sqrt(np.mean(np.sum(d ** 2, axis=1)))),
                     "cadence_hz": float(freqs[band][np.argmax(power[band])]),
                     "turn_deg_s": float(np.abs(np.degrees(feats[sl, 2].mean())))})
    return rows


def correlations(rows: list[dict]) -> dict:
    """The speed's correlation with each cue over ``rows`` (NaN where either does not vary), the horizontal RMS's
    with the turn rate, their count and the speed's spread (std, m/s)."""
    def corr(a: str, b: str) -> float:
        x, y = (np.array([r[k] for r in rows]) for k in (a, b))
        return float(np.corrcoef(x, y)[0, 1]) if len(rows) >= 3 and x.std() > 0 and y.std() > 0 else float("nan")
    speed = np.array([r["speed_m_s"] for r in rows])
    out = {"blocks": len(rows), "speed_std_m_s": float(speed.std()) if len(rows) else float("nan")}
    out.update({cue: corr("speed_m_s", cue) for cue in CUES})
    for cue, key in (("vertical_m_s2", "vertical_log_slope"), ("horizontal_m_s2", "horizontal_log_slope")):
        out[key] = log_slope(speed, np.array([r[cue] for r in rows]))
    out["horizontal_turn_log_slope"] = log_slope(np.array([r["turn_deg_s"] for r in rows]) / 10.0,
                                                 np.array([r["horizontal_m_s2"] for r in rows]))
    out["horizontal_vs_turn"] = corr("horizontal_m_s2", "turn_deg_s")
    return out


def log_slope(speed: np.ndarray, cue: np.ndarray) -> float:
    """d log(cue / mean cue) / d speed (per unit of ``speed``) by least squares over the blocks; NaN for fewer than 3,
    no spread or a cue that is not positive."""
    if len(speed) < 3 or speed.std() == 0 or not (cue > 0).all():
        return float("nan")
    x = speed - speed.mean()
    y = np.log(cue / cue.mean())
    return float((x * (y - y.mean())).sum() / (x * x).sum())


def segments(rows: list[dict]) -> list[list[dict]]:
    """``rows`` of one walk cut where the placement changes (a block left out between two keeps them apart only
    when the placement differs)."""
    out: list[list[dict]] = []
    for r in rows:
        if out and out[-1][-1]["placement"] == r["placement"]:
            out[-1].append(r)
        else:
            out.append([r])
    return out


def world_summary(sequences, block_s: float = BLOCK_S) -> dict:
    """Per placement: the number of segments of at least MIN_BLOCKS blocks and the median of each correlation."""
    per: dict[str, list[dict]] = {}
    for seq in sequences:
        for seg in segments(block_rows(seq, block_s)):
            if len(seg) >= MIN_BLOCKS:
                per.setdefault(seg[0]["placement"], []).append(correlations(seg))
    return {p: {"segments": len(c), **{k: float(np.nanmedian([x[k] for x in c]))
                                              for k in ("speed_std_m_s", *CUES, *SLOPES, "horizontal_vs_turn")}}
            for p, c in sorted(per.items())}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--version", type=int, default=6, help="the synthetic generator version")
    p.add_argument("--walks", type=int, default=30, help="synthetic walks of 120 s (seed 0)")
    p.add_argument("--block-s", type=float, default=BLOCK_S, help="block length, s")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "within_walk_cues.json")
    a = p.parse_args()
    if not REAL.is_dir():
        print(f"{REAL}: not found (the four OxIOD walks); nothing was run", file=sys.stderr)
        return 2
    if not a.block_s > 0:
        print(f"--block-s must be positive, got {a.block_s}", file=sys.stderr)
        return 2
    import tempfile

    from ckanio.data.dataset import load_dataset
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    res = {"block_s": a.block_s, "min_speed_m_s": MIN_SPEED_M_S, "min_blocks": MIN_BLOCKS, "walks": {}}
    for seq in load_dataset(f"oxiod:{REAL}", rate_hz=200.0):
        res["walks"][seq.name] = correlations(block_rows(seq, a.block_s))
        print(seq.name, {k: round(v, 2) for k, v in res["walks"][seq.name].items()}, flush=True)
    with tempfile.TemporaryDirectory() as tmp:   # the world made here, removed after
        data = write_dataset(Path(tmp) / "world", a.walks, 0, SynthConfig.of(a.version, duration_s=120.0))
        res["world"] = {"version": a.version, "walks": a.walks,
                        "placements": world_summary(load_dataset(f"synthetic:{data}", rate_hz=200.0), a.block_s)}
    for place, row in res["world"]["placements"].items():
        print(f"v{a.version} {place}", {k: round(v, 2) for k, v in row.items()}, flush=True)
    a.out.write_text(json.dumps(stamp(res), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
