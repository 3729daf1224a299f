"""Where each real walk's speed cues lie in a synthetic world: cadence and step amplitude at the walk's own speed.

A model that reads the walking speed from the step's amplitude or from the cadence can only be right on a real walker
whose amplitude and cadence at that speed the synthetic walkers share. Per real OxIOD handheld walk, from the gait
statistics of ckanio/data/gait.py (4-s windows every 2 s):

    speed_m_s, step_hz, acc_std_m_s2       the walk's medians over its walking windows
    step_hz_percentile                      where its step_hz lies among the world's hand-held walking windows of the
                                            same speed (within SPEED_BAND_M_S): 50 = a typical synthetic walker,
                                            under 10 = steps longer than nine synthetic walkers in ten
    acc_std_percentile                      the same for the |acc| std (the step's amplitude)
    gyro_rms_straight_rad_s, ..._percentile the |gyro| RMS of its straight walking windows (turning under 10 deg/s:
                                            the hand's rocking and shake, no turn) and where it lies among the world's
                                            straight hand-held walking windows (any speed)
    step_length_m                           speed / step_hz; the world's median at that speed beside it
    lever_m                                 how far ahead of the turning axis the phone is held: the slope of the
                                            phone's lateral velocity (across its forward axis, 1-s windows, the
                                            Vicon rig's orientation) against the turn rate, v_lat = lever * omega
                                            (the phone in a turning hand moves sideways; a synthetic walk's truth is
                                            the body, which does not)
    centripetal_gain, centripetal_angle_deg the window's mean horizontal world-frame acceleration against omega z x v
                                            over the 1-s windows turning faster than 20 deg/s (a complex least-squares
                                            gain; 1 and 0 deg: a steady turn's acceleration is what v and omega say)

Per user and for the world's hand-held windows, the gait by turn rate (``gait_by_turn``: median speed, cadence, |acc|
std and |gyro| RMS of the 4-s walking windows in each TURN_BINS bin of their turn rate); per user and for the whole
world, the speed by the turn rate of 1-s windows (``speed_by_turn``: does the walker slow in turns?).

With ``--runs``: for each trained run (its ``RUN-oxiod`` inference beside it, as benchmarks/sim_to_real.py names
them), the distance it walks by the window's turn rate (|mean world-z gyro| over the window, deg/s, in TURN_BINS):
sum |v^| / sum |v|, and the median heading error |angle(v^, v)|, over the walking windows (true speed > 0.5 m/s) of
each real user and of the run's own synthetic
test walks, and "user N (rig)" from ``RUN-oxiod-rig`` (the Vicon rig's orientation) where that inference exists. A
world that covers the real turns gives flat rows. "synthetic test by placement": the same ratio on the run's own test
walks per placement, with the correlation of predicted and true speed over those windows (can it read the speed in
its own world, placement by placement?). "real path ratio": the run's path ratio per real walk (RUN-oxiod); "real
speed ratio": sum |v^| / sum |v| over all its windows (the window speeds alone: a direction that jitters from
window to window walks a shorter path at the same speeds); "real ATE split": per real walk the yaw-aligned ATE of
the run's trajectory, of its window speeds along the true directions, and of the true speeds along its directions;
"real speed tracking": per real walk, its windows' estimated and true speeds averaged over blocks of 10 s, their
correlation and slope (does the estimate follow the walker from one 10 s to the next?), the slope's 95 % t interval,
the spread (std) of the true block speeds it is read over, the blocks' RMS and mean error (a slope read over a narrow
spread of speeds is loose: the interval says how loose).

    python benchmarks/speed_cues.py [--version 4] [--walks 30] [--runs RUN ...] [--heading-fusion T]
                                                                        # a minute, +10 s a run, 2 cores

``--heading-fusion T`` reads each run's real walks from its inference with heading fusion (RUN-oxiod-fused<T>; T may be
walk, live or grip, ckanio/eval/heading_fusion.py).

Writes benchmarks/speed_cues.json. Needs ../shared/data/oxiod_handheld. Diagnosis for issue "Real phones, round two"
(docs/real-walks.md, "Round four").
"""

from __future__ import annotations

import argparse
import json
import sys
import sys as _sys
import tempfile
from pathlib import Path
from pathlib import Path as _Path

import numpy as np

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)
from sim_to_real_methods import inference_tag  # noqa: E402  (sim_to_real.py's inference folders)
from sim_to_real_report import fusion_label  # noqa: E402

from ckanio.eval.heading_fusion import LIVE, LIVE_GRIP, parse_hold  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"
SPEED_BAND_M_S = 0.1
STRAIGHT_DEG_S = 10.0
TURN_BINS = ((0, 10), (10, 20), (20, 35), (35, 60), (60, None))
SPEED_TURN_BINS = ((0, 20), (20, 45), (45, 70), (70, None))
"""The turn-rate bins (deg/s) of ``speed_by_turn``'s 1-s windows (a second turns faster than four)."""
USERS = {"user 1": ("handheld_data1_imu2", "handheld_data1_imu3"),
         "user 2": ("multi-users_user2_imu4", "multi-users_user2_imu5")}
AXES = {f"{sign}{name}": sign_v * np.eye(3)[i] for i, name in enumerate("xyz") for sign, sign_v in (("+", 1), ("-", -1))}


def percentile_of(x: float, sample: np.ndarray) -> float:
    """The share of ``sample`` below x, in per cent (ties count half)."""
    return float(100.0 * ((sample < x).mean() + 0.5 * (sample == x).mean()))


def cues(real, world) -> dict:
    """{walk: figures} of the module doc; ``real`` {walk: GaitWindows}, ``world`` one GaitWindows (hand-held only)."""
    ok = world.walking & np.isfinite(world.step_hz)
    straight_world = world.gyro_rms_rad_s[ok & (world.turn_deg_s < STRAIGHT_DEG_S)]
    out = {}
    for name, g in real.items():
        w = g.walking & np.isfinite(g.step_hz)
        speed, step, acc = (float(np.median(a[w])) for a in (g.speed_m_s, g.step_hz, g.acc_std_m_s2))
        near = ok & (np.abs(world.speed_m_s - speed) <= SPEED_BAND_M_S)
        out[name] = {"speed_m_s": speed, "step_hz": step, "acc_std_m_s2": acc, "step_length_m": speed / step,
                     "world_windows_at_this_speed": int(near.sum()),
                     "world_step_hz_median": float(np.median(world.step_hz[near])),
                     "world_step_length_m_median": float(np.median(world.speed_m_s[near] / world.step_hz[near])),
                     "world_acc_std_median_m_s2": float(np.median(world.acc_std_m_s2[near])),
                     "step_hz_percentile": percentile_of(step, world.step_hz[near]),
                     "acc_std_percentile": percentile_of(acc, world.acc_std_m_s2[near])}
        rocking = float(np.median(g.gyro_rms_rad_s[w & (g.turn_deg_s < STRAIGHT_DEG_S)]))
        out[name].update(gyro_rms_straight_rad_s=rocking, world_gyro_rms_straight_median_rad_s=float(np.median(straight_world)),
                         gyro_rms_straight_percentile=percentile_of(rocking, straight_world))
    return out


def lever(seq, window_s: float = 1.0) -> dict:
    """The phone's lateral velocity against the turn rate over 1-s walking windows (module doc): the forward axis is
    the device axis whose horizontal direction the phone moves along most; (lever_m, offset_m_s, corr)."""
    from ckanio.utils.geometry import quat_rotate
    n = int(round(window_s * seq.rate_hz))
    v = np.gradient(seq.p_world[:, :2], axis=0) * seq.rate_hz
    omega = quat_rotate(seq.q_world_device, seq.gyro)[:, 2]
    starts = [s for s in range(0, seq.n - n, n // 2) if np.linalg.norm(v[s:s + n], axis=1).mean() > 0.3]
    best = None
    for name, axis in AXES.items():
        f = quat_rotate(seq.q_world_device, np.broadcast_to(axis, (seq.n, 3)))[:, :2]
        rows = []
        for s in starts:
            d = f[s:s + n].mean(0)
            if np.linalg.norm(d) < 0.3:          # the axis stands near vertical here
                continue
            d /= np.linalg.norm(d)
            vm = v[s:s + n].mean(0)
            rows.append((omega[s:s + n].mean(), vm @ d, vm @ np.array([-d[1], d[0]])))
        if len(rows) > 50 and (best is None or np.mean([r[1] for r in rows]) > best[1]):
            best = (name, float(np.mean([r[1] for r in rows])), np.array(rows))
    name, forward, rows = best
    slope, offset = np.polyfit(rows[:, 0], rows[:, 2], 1)
    acc = quat_rotate(seq.q_world_device, seq.acc)[:, :2]
    measured, expected = [], []
    for s in starts:
        vm, w = v[s:s + n].mean(0), omega[s:s + n].mean()
        if abs(np.degrees(w)) > 20.0:
            measured.append(complex(*acc[s:s + n].mean(0)))
            expected.append(w * complex(-vm[1], vm[0]))        # omega z x v
    m, e = np.array(measured), np.array(expected)
    gain = complex(np.conj(e) @ m / (np.conj(e) @ e))
    return {"forward_axis": name, "lever_m": float(slope), "offset_m_s": float(offset),
            "corr": float(np.corrcoef(rows[:, 0], rows[:, 2])[0, 1]), "windows": int(len(rows)),
            "centripetal_gain": abs(gain), "centripetal_angle_deg": float(np.degrees(np.angle(gain))),
            "turning_windows": int(len(m))}


def by_turn(predictions: dict, window: int, walks: tuple[str, ...] | None = None) -> dict:
    """{bin label: distance ratio, the median heading error |angle(v^, v)| (deg), and the window count} over the
    walking windows (``window`` samples) of ``walks`` (all: None). The heading error is ckanio/explain/drift.py's."""
    from ckanio.explain.drift import decompose
    g, p, turn, err = [], [], [], []
    for name, r in predictions.items():
        if walks is not None and name not in walks:
            continue
        f, ws = r["features"], r["window_start"]
        turn += [abs(np.degrees(f[s:s + window, 2].mean())) for s in ws]   # features: [gyro_world, acc_world]
        g += list(np.linalg.norm(r["v_gt"], axis=1))
        p += list(np.linalg.norm(r["v_pred"], axis=1))
        err += list(np.abs(decompose(r["t_window"], r["v_gt"], r["v_pred"]).heading_error_deg))
    g, p, turn, err = map(np.asarray, (g, p, turn, err))
    out = {}
    for lo, hi in TURN_BINS:
        m = (g > 0.5) & (turn >= lo) & (turn < (hi or np.inf))
        out[bin_label(lo, hi)] = {"ratio": float(p[m].sum() / g[m].sum()) if m.any() else float("nan"),
                                   "heading_err_deg": float(np.median(err[m])) if m.any() else float("nan"),
                                   "windows": int(m.sum())}
    return out


def bin_label(lo: float, hi: float | None) -> str:
    return f"{lo}-{hi} deg/s" if hi else f"over {lo} deg/s"


def gait_by_turn(g) -> dict:
    """{bin label: median speed_m_s, step_hz, acc_std_m_s2, gyro_rms_rad_s and the window count} of GaitWindows
    ``g``'s walking windows by their turn rate (does the walker slow in turns, and step less?)."""
    ok = g.walking & np.isfinite(g.step_hz)
    out = {}
    for lo, hi in TURN_BINS:
        m = ok & (g.turn_deg_s >= lo) & (g.turn_deg_s < (hi or np.inf))
        out[bin_label(lo, hi)] = {"windows": int(m.sum()), **({k: float(np.median(getattr(g, k)[m])) for k in
                                  ("speed_m_s", "step_hz", "acc_std_m_s2", "gyro_rms_rad_s")} if m.any() else {})}
    return out


def speed_by_turn(sequences, window_s: float = 1.0) -> dict:
    """{bin: median speed (m/s), its ratio to the first bin's and the window count} over the 1-s walking windows
    (true speed over 0.3 m/s) of ``sequences`` by their turn rate (|mean world-z gyro|, deg/s; SPEED_TURN_BINS): does
    the walker slow in turns? (The world's rows take every placement: the speed and the turn are the body's.)"""
    from ckanio.data.windows import frame_velocity
    from ckanio.utils.geometry import quat_rotate
    rows = []
    for seq in sequences:
        n = int(round(window_s * seq.rate_hz))
        wz = quat_rotate(seq.q_world_device, seq.gyro)[:, 2]
        speed = np.linalg.norm(frame_velocity(seq, 2), axis=1)
        rows += [(abs(np.degrees(wz[a:a + n].mean())), speed[a:a + n].mean()) for a in range(0, len(seq.t) - n + 1, n)]
    turn, speed = np.asarray(rows).T
    out, first = {}, None
    for lo, hi in SPEED_TURN_BINS:
        m = (speed > 0.3) & (turn >= lo) & (turn < (hi or np.inf))
        med = float(np.median(speed[m])) if m.any() else float("nan")
        first = med if first is None else first
        out[bin_label(lo, hi)] = {"windows": int(m.sum()), "speed_m_s": med, "ratio_to_straight": med / first}
    return out


def by_placement(predictions: dict, data_spec: str) -> dict:
    """{placement: distance ratio, speed correlation and window count} over the walking windows (true speed > 0.5
    m/s) of synthetic test walks, labelled from each walk's info.json (ckanio/explain/motion_context.py)."""
    from ckanio.explain.motion_context import walk_info, window_context
    rows: dict[str, list] = {}
    for name, r in predictions.items():
        labels = window_context(r["t_window"], r["v_gt"], walk_info(data_spec, name)).get("placement")
        if labels is None:
            continue
        g, p = np.linalg.norm(r["v_gt"], axis=1), np.linalg.norm(r["v_pred"], axis=1)
        for k in np.flatnonzero(g > 0.5):
            rows.setdefault(str(labels[k]), []).append((p[k], g[k]))
    out = {}
    for place, pg in sorted(rows.items()):
        pg = np.asarray(pg)
        out[place] = {"ratio": float(pg[:, 0].sum() / pg[:, 1].sum()),
                      "speed_corr": float(np.corrcoef(pg[:, 0], pg[:, 1])[0, 1]), "windows": int(len(pg))}
    return out


def speed_ratio(predictions: dict) -> dict:
    """{walk: sum |v^| / sum |v|} over all of each walk's windows (module doc, "real speed ratio")."""
    return {name: float(np.linalg.norm(r["v_pred"], axis=1).sum() / np.linalg.norm(r["v_gt"], axis=1).sum())
            for name, r in predictions.items()}


BLOCK_S = 10.0
"""The blocks of "real speed tracking": does the estimate follow a walk's speed from one 10 s to the next?"""


def slope_interval(x: np.ndarray, y: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """(slope, low, high): the least-squares slope of ``y`` on ``x`` and its t interval (n - 2 degrees of freedom,
    the residuals' spread over the spread of x): how well so few blocks over so narrow a range of speeds pin it."""
    from ckanio.study.stats import t_quantile
    b, a = np.polyfit(x, y, 1)
    n = len(x)
    se = np.sqrt(np.sum((y - a - b * x) ** 2) / (n - 2) / np.sum((x - x.mean()) ** 2))
    half = t_quantile(0.5 + level / 2, n - 2) * se
    return float(b), float(b - half), float(b + half)


def speed_tracking(predictions: dict, block_s: float = BLOCK_S) -> dict:
    """{walk: {corr, slope, slope_ci95, true_std_m_s, rmse_m_s, bias_m_s, blocks}}: the walk cut into blocks of
    ``block_s`` by window time, each block's mean estimated against its mean true speed: their correlation, the
    least-squares slope (1: every change followed, 0: one speed throughout) with its 95 % interval, the spread of the
    true block speeds it is read over, the blocks' RMS error and their mean error; module doc, "real speed
    tracking"."""
    out = {}
    for name, r in predictions.items():
        block = np.floor((r["t_window"] - r["t_window"][0]) / block_s).astype(int)
        n = np.bincount(block)
        keep = n >= 0.9 * np.max(n)                       # whole blocks only (the last is cut short)
        est = np.bincount(block, np.linalg.norm(r["v_pred"], axis=1))[keep] / n[keep]
        true = np.bincount(block, np.linalg.norm(r["v_gt"], axis=1))[keep] / n[keep]
        slope, lo, hi = slope_interval(true, est)
        out[name] = {"corr": float(np.corrcoef(est, true)[0, 1]), "slope": slope, "slope_ci95": [lo, hi],
                     "true_std_m_s": float(np.std(true)), "rmse_m_s": float(np.sqrt(np.mean((est - true) ** 2))),
                     "bias_m_s": float(np.mean(est - true)),
                     "blocks": int(keep.sum())}
    return out


def ate_split(predictions: dict, window: int, live: bool = False) -> dict:
    """{walk: yaw-aligned ATE (m) of the model's trajectory, of its window speeds along the true directions, and of
    the true speeds along its directions} (module doc, "real ATE split"): which half of the estimate costs the ATE.
    ``live``: the predictions are the live hold's (their positions turned by ``heading_hold``, as the run's)."""
    from ckanio.eval.integrate import integrate_velocity
    from ckanio.eval.metrics import trajectory_metrics
    def unit(x: np.ndarray) -> np.ndarray:
        return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-9)
    out = {}
    for name, r in predictions.items():
        v, g = r["v_pred"], r["v_gt"]
        t, starts = r["t_features"], r["window_start"]
        rate = 1.0 / float(np.median(np.diff(t)))
        row = {}
        for label, vel in (("model", v), ("its speed, true heading", np.linalg.norm(v, axis=1)[:, None] * unit(g)),
                           ("true speed, its heading", np.linalg.norm(g, axis=1)[:, None] * unit(v))):
            hold = r["heading_hold"] if live and label != "its speed, true heading" else None
            _, pos = integrate_velocity(t, starts, window, vel, r["p_gt"][0], hold)
            row[label] = trajectory_metrics(pos, r["p_gt"], rate)["ate_yaw_aligned_m"]
        out[name] = row
    return out


def run_turns(run: Path, fusion_s: float | str | None = None) -> dict:
    """One run's rows (module doc, ``--runs``): the distance ratio by turn rate on the real walks (RUN-oxiod, and
    RUN-oxiod-rig where it exists) and on its synthetic test walks, the latter by placement, and its real path and speed
    ratios; with ``fusion_s`` the real walks' rows from its inference with heading fusion (RUN-oxiod-fused<T>)
    instead."""
    from ckanio.storage.run_folder import read_config, read_predictions, run_data
    window = int(read_config(run)["windows"]["window"])
    real_dir = run.parent / inference_tag(run.name, fusion=fusion_s)
    real = read_predictions(real_dir)
    out = {user: by_turn(real, window, walks) for user, walks in USERS.items()}
    out["real speed ratio"] = speed_ratio(real)
    out["real speed tracking"] = speed_tracking(real)
    out["real ATE split"] = ate_split(real, window, fusion_s == LIVE)
    rig = run.parent / inference_tag(run.name, "oxiod-rig")
    if fusion_s is None and (rig / "metrics.json").exists():  # the rig rows are unfused: not mixed in
        real = read_predictions(rig)
        out.update({f"{user} (rig)": by_turn(real, window, walks) for user, walks in USERS.items()})
    import pandas as pd
    out["real path ratio"] = {str(r["sequence"]): float(r["path_ratio"])
                              for _, r in pd.read_csv(real_dir / "metrics.csv").iterrows()}
    synth = read_predictions(run)
    out["synthetic test"] = by_turn(synth, window)
    out["synthetic test by placement"] = by_placement(synth, run_data(run))
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--version", type=int, default=4, help="the synthetic generator version")
    p.add_argument("--walks", type=int, default=30, help="synthetic walks of 120 s (seed 0: the demo's world)")
    p.add_argument("--runs", type=Path, nargs="*", default=[], help="trained runs, each with RUN-oxiod beside it")
    p.add_argument("--heading-fusion", type=parse_hold, default=None,
                   help="read each run's real walks from its inference with heading fusion T s (RUN-oxiod-fused<T>)")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "speed_cues.json")
    a = p.parse_args()
    if a.heading_fusion == LIVE_GRIP:
        print("--heading-fusion live-grip: the ATE split does not read its shown positions; use live or grip",
              file=sys.stderr)
        return 2
    if not REAL.is_dir():
        print(f"{REAL}: not found (the four OxIOD walks); nothing was run", file=sys.stderr)
        return 2
    from ckanio.data.dataset import load_dataset
    from ckanio.data.gait import GaitWindows, gait_windows
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    with tempfile.TemporaryDirectory(prefix="ckanio-speed-cues-") as tmp:
        data = write_dataset(Path(tmp) / "world", a.walks, 0, SynthConfig.of(a.version, duration_s=120.0))
        world_seqs = load_dataset(f"synthetic:{data}")
        world = GaitWindows.concat([gait_windows(s) for s in world_seqs])
        world_speed = speed_by_turn(world_seqs)
    handheld = world.placement == "handheld"
    world = GaitWindows(*(getattr(world, f)[handheld] for f in GaitWindows.__dataclass_fields__))
    real = {s.name: gait_windows(s) for s in load_dataset(f"oxiod:{REAL}")}
    res = {"world": f"generator v{a.version}, {a.walks} walks of 120 s, seed 0, hand-held walking windows",
           "speed_band_m_s": SPEED_BAND_M_S, "walks": cues(real, world)}
    rig = load_dataset(f"oxiod-rig:{REAL}")  # the Vicon rig's drift-free orientation
    for seq in rig:
        res["walks"][seq.name].update(lever(seq))
    res["gait_by_turn"] = {user: gait_by_turn(GaitWindows.concat([real[w] for w in walks]))
                           for user, walks in USERS.items()}
    res["gait_by_turn"]["world, hand-held"] = gait_by_turn(world)
    res["speed_by_turn"] = {user: speed_by_turn([q for q in rig if q.name in walks]) for user, walks in USERS.items()}
    res["speed_by_turn"]["world"] = world_speed
    res["runs"] = {r.name: run_turns(r, a.heading_fusion) for r in a.runs}
    if a.heading_fusion is not None:
        res["real walks read"] = f"{inference_tag('RUN', fusion=a.heading_fusion)} ({fusion_label(a.heading_fusion)})"
    (a.out).write_text(json.dumps(stamp(res), indent=1) + "\n")
    for name, r in res["walks"].items():
        print(f"{name}: {r['speed_m_s']:.2f} m/s, {r['step_hz']:.2f} Hz (world {r['world_step_hz_median']:.2f}, "
              f"percentile {r['step_hz_percentile']:.0f}), step {r['step_length_m']:.2f} m "
              f"(world {r['world_step_length_m_median']:.2f}), |acc| std {r['acc_std_m_s2']:.2f} "
              f"(world {r['world_acc_std_median_m_s2']:.2f}, percentile {r['acc_std_percentile']:.0f}), lever "
              f"{r['lever_m']:.2f} m (axis {r['forward_axis']}, corr {r['corr']:.2f}), centripetal "
              f"{r['centripetal_gain']:.2f} at {r['centripetal_angle_deg']:.0f} deg, straight |gyro| RMS "
              f"{r['gyro_rms_straight_rad_s']:.2f} (percentile {r['gyro_rms_straight_percentile']:.0f})")
    for run, rows in res["runs"].items():
        print(f"{run} real path ratio: " + ", ".join(f"{w} {x:.2f}" for w, x in rows["real path ratio"].items()))
        print(f"{run} real speed tracking ({BLOCK_S:g}-s blocks, corr / slope): " + ", ".join(
            f"{w} {x['corr']:.2f} / {x['slope']:.2f}" for w, x in rows["real speed tracking"].items()))
        for part, bins in ((k, v) for k, v in rows.items() if not k.startswith("real ")):
            print(f"{run} {part}: " + ", ".join(f"{b} {x['ratio']:.2f} ({x['windows']}"
                                                + (f", corr {x['speed_corr']:.2f})" if "speed_corr" in x else ")")
                                                for b, x in bins.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
