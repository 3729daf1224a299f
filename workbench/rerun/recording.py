"""Write one Rerun recording (.rrd) of one or several runs, every model in ONE recording so the
views line up. The only module besides blueprint.py and rerun_viewer.py that imports rerun.

Entity paths (``S`` a test sequence, ``M`` a model label; 2-D predictions are drawn in the
z = 0 plane; positions m, world frame z up; Spatial2D views show -y, since their y points down):

    /S/world/gt/path, /S/world/M/path         LineStrips3D, static (decimated for drawing)
    /S/world/gt/now,  /S/world/M/now          Points3D + Arrows3D (heading) on the time line
    /S/topdown/gt, /S/topdown/M               LineStrips2D, static
    /S/error/M        Scalars, position error (m) per frame
    /S/pde_time/M     Scalars, drift so far / distance so far (m/m)
    /S/pde_distance/M BarChart, static: PDE (%) over distance travelled (m, the abscissa)
    /S/velocity/{x,y[,z]}/{gt,M}              Scalars at window centres (m/s)
    /S/imu/world/{gyro,acc}/{x,y,z}           Scalars, the model input (world frame, rad/s and m/s^2)
    /S/imu/device/{gyro,acc}/{x,y,z}          Scalars, the raw calibrated IMU (device frame)
    /S/metrics        TextDocument (markdown table);  /S/metrics_bar/{ate_m,rte_m,pde}  BarChart
    /model/M/chebykan/<layer>/{learned,init}  LineStrips2D, static: phi(x) per input channel
    /model/M/chebykan/basis                   LineStrips2D, static: T_0..T_n(tanh x)
    /model/M/eksa/S/w<k>/{approx,exact}       Tensor (L_R x L_R), static: the run's kernel, exp(rho^2)
    /model/M/eksa/S/w<k>/diagnostic           TextDocument, static: kernel and "uniform: this attention averages" or not
    /model/M/health/...                       the training health record on the ``step`` timeline (health.py)

Timelines: ``time`` (duration, s) and ``frame`` (sequence, frame index in the sequence).
"""

from __future__ import annotations

import hashlib
import os
import re
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ckanio.explain import attention_stats
from ckanio.models.layers.chebykan import chebykan_layers
from ckanio.utils.errors import CkanioError
from ckanio.utils.progress import Progress
from workbench import run_view
from workbench.figures.colors import GT_COLOR, model_color
from workbench.rerun.blueprint import build_blueprint
from workbench.rerun.health import log_health

APP_ID = "ckanio-workbench"
PDE_MIN_DISTANCE_M = 5.0
DEFAULT_LIMITS = {"path": 5_000, "series": 5_000}
"""Points drawn per static path and per time series of a sequence: enough for 2 Hz gait in a
2-minute walk (42 Hz). Metrics always use the full rate; ``full_rate=True`` logs every frame."""


@dataclass
class _Sink:
    """Where one recording goes: the stream, the rerun module, and this recording's draw limits."""
    rec: object
    rr: object
    limits: dict[str, int]


def _heading(p: np.ndarray) -> np.ndarray:
    """(N, 3) -> (N, 3) unit-ish direction of travel (0.5 m arrows), from central differences."""
    d = np.gradient(p, axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return np.where(n > 1e-9, d / np.maximum(n, 1e-9), 0.0).astype(np.float32) * 0.5


def labels_for(runs: list[run_view.RunView]) -> list[str]:
    """Unique entity-safe labels: the model name, or model.run-folder when names repeat."""
    names = [r.name for r in runs]
    out = [n if names.count(n) == 1 else f"{n}.{r.path.name}" for n, r in zip(names, runs)]
    out = [re.sub(r"[^A-Za-z0-9_.\-]", "_", o) for o in out]
    return [o if out.count(o) == 1 else f"{o}.{k}" for k, o in enumerate(out)]


def _log_series(s, path: str, t: np.ndarray, frames: np.ndarray, values: np.ndarray,
                color: tuple[int, int, int] | None = None, name: str | None = None) -> None:
    """One scalar time series, decimated for drawing; NaN samples are dropped."""
    idx = run_view.decimate(len(t), s.limits["series"])
    idx = idx[np.isfinite(np.asarray(values)[idx])]
    if color is not None:
        s.rec.log(path, s.rr.SeriesLines(colors=[color], names=[name or path.rsplit("/", 1)[-1]]), static=True)
    s.rec.send_columns(path, indexes=[s.rr.TimeColumn("time", duration=t[idx]), s.rr.TimeColumn("frame", sequence=frames[idx])],
                     columns=s.rr.Scalars.columns(scalars=np.asarray(values, np.float64)[idx]))


def _log_trajectory(s, base: str, key: str, t, frames, p3, color) -> None:
    keep = run_view.decimate(len(p3), s.limits["path"])
    s.rec.log(f"{base}/world/{key}/path", s.rr.LineStrips3D([p3[keep]], colors=[color], radii=[0.05]), static=True)
    flipped = p3[keep][:, :2] * np.array([1.0, -1.0], np.float32)
    s.rec.log(f"{base}/topdown/{key}", s.rr.LineStrips2D([flipped], colors=[color], radii=[0.08]), static=True)
    idx = run_view.decimate(len(t), s.limits["series"])
    n = len(idx)
    times = [s.rr.TimeColumn("time", duration=t[idx]), s.rr.TimeColumn("frame", sequence=frames[idx])]
    s.rec.send_columns(f"{base}/world/{key}/now", indexes=times,
                     columns=[*s.rr.Points3D.columns(positions=p3[idx]).partition([1] * n),
                              *s.rr.Arrows3D.columns(vectors=_heading(p3)[idx], origins=p3[idx]).partition([1] * n)])
    s.rec.log(f"{base}/world/{key}/now", s.rr.Points3D.from_fields(colors=[color], radii=[0.25]),
            s.rr.Arrows3D.from_fields(colors=[color]), static=True)


def _log_frame(s, seq: str, label: str, pred: dict, fw: np.ndarray, color) -> None:
    """/S/world/M/frame: the canonical frame's first axis as arrows along the model's walk, beside
    /S/world/gt/direction (the walking direction along the truth); /S/frame_offset/M: frame heading minus walking
    direction (deg) per window (ckanio/explain/frame_heading.py)."""
    from ckanio.explain.frame_heading import heading_offsets, walking_direction
    p3 = run_view.as_xyz(pred["p_pred"], np.float32)
    for key, p, h in ((f"{label}/frame", p3, pred["frame_heading"]),
                      ("gt/direction", run_view.as_xyz(pred["p_gt"], np.float32), walking_direction(pred["v_gt"]))):
        seg = run_view.window_arrows(pred["t"], p, pred["t_window"], h)
        s.rec.log(f"/{seq}/world/{key}", s.rr.Arrows3D(origins=seg[:, 0], vectors=seg[:, 1] - seg[:, 0],
                                                       colors=[color if key.endswith("frame") else GT_COLOR]), static=True)
    offset = np.degrees(heading_offsets(pred["v_gt"], pred["frame_heading"]))
    _log_series(s, f"/{seq}/frame_offset/{label}", pred["t_window"], fw, offset, color, f"frame - walking {label}")


def _log_hold(s, seq: str, label: str, pred: dict, fw: np.ndarray, color,
              h: np.ndarray, right: np.ndarray) -> None:
    """/S/hold/M: a heading-fused run's hold ``h`` (deg, the phone's angle to the walking direction it walked by) and
    /S/hold/M/truth, the one that was right (run_view.holds); where they part, the trajectory turns away from the
    truth."""
    _log_series(s, f"/{seq}/hold/{label}", pred["t_window"], fw, np.degrees(h), color, f"hold {label}")
    _log_series(s, f"/{seq}/hold/{label}/truth", pred["t_window"], fw, np.degrees(right), GT_COLOR,
                f"the right hold for {label}")


def _pde_by_distance(s, distance: np.ndarray, pde: np.ndarray, color, n_bins: int = 100):
    """PDE (%) against distance travelled (m) as a bar chart on a distance abscissa."""
    ok = np.isfinite(pde)
    if not ok.any():
        return s.rr.BarChart(np.zeros(1), abscissa=np.zeros(1), color=color)
    edges = np.linspace(distance[ok][0], distance[ok][-1], n_bins + 1)
    at = np.clip(np.searchsorted(distance, edges[1:]), 0, len(distance) - 1)  # PDE at each bin's end
    return s.rr.BarChart(100 * np.nan_to_num(pde[at]), abscissa=edges[1:], widths=np.diff(edges) * 0.9, color=color)


def _log_sequence(s, seq: str, runs: list[run_view.RunView], labels: list[str]) -> None:
    run_view.check_comparable(runs, seq)
    first = runs[0].predictions[seq]
    t, d = first["t"], first["p_gt"].shape[1]
    start_frame = int(first["window_start"][0]) + runs[0].window // 2 if "window_start" in first else 0
    frames = np.arange(len(t)) + start_frame
    _log_trajectory(s, f"/{seq}", "gt", t, frames, run_view.as_xyz(first["p_gt"], np.float32), GT_COLOR)
    tw = first["t_window"]
    fw = (first["window_start"] + runs[0].window // 2) if "window_start" in first else np.arange(len(tw))
    for a, axis in enumerate("xyz"[:d]):
        _log_series(s, f"/{seq}/velocity/{axis}/gt", tw, fw, first["v_gt"][:, a], GT_COLOR, f"v{axis} gt")
    rows = ["| model | ate_m | rte_m | pde | ate_euclid_m | rte_euclid_m |", "|---|---|---|---|---|---|"]
    for run, label, k in zip(runs, labels, range(len(runs))):
        pred, color = run.predictions[seq], model_color(k)
        curves = run_view.sequence_curves(pred)
        _log_trajectory(s, f"/{seq}", label, pred["t"], frames, run_view.as_xyz(pred["p_pred"], np.float32), color)
        _log_series(s, f"/{seq}/error/{label}", pred["t"], frames, curves["error_m"], color, label)
        # PDE = drift / distance is meaningless over the first metres; drawn from PDE_MIN_DISTANCE_M on
        pde = np.where(curves["distance_m"] >= PDE_MIN_DISTANCE_M, curves["pde"], np.nan)
        _log_series(s, f"/{seq}/pde_time/{label}", pred["t"], frames, pde, color, label)
        s.rec.log(f"/{seq}/pde_distance/{label}", _pde_by_distance(s, curves["distance_m"], pde, color), static=True)
        for a, axis in enumerate("xyz"[:d]):
            _log_series(s, f"/{seq}/velocity/{axis}/{label}", pred["t_window"], fw, pred["v_pred"][:, a],
                        color, f"v{axis} {label}")
        if "frame_heading" in pred:  # a model in the canonical frame: its first axis along its walk, the offset
            _log_frame(s, seq, label, pred, fw, color)
        fused = run_view.holds(pred)  # heading fusion (workbench infer --heading-fusion): its hold and the right one
        if fused is not None:
            _log_hold(s, seq, label, pred, fw, color, *fused)
        m = run.metrics[seq]
        rows.append(f"| {label} | {m['ate_m']:.3f} | {m['rte_m']:.3f} | {m['pde']:.4f} | "
                    f"{m['ate_euclid_m']:.3f} | {m['rte_euclid_m']:.3f} |")
    for metric in ("ate_m", "rte_m", "pde"):
        s.rec.log(f"/{seq}/metrics_bar/{metric}", s.rr.BarChart([runs[k].metrics[seq][metric] for k in range(len(runs))]),
                static=True)
    text = (f"## {seq}\n\nModels, in bar order: {', '.join(labels)}.\n\n" + "\n".join(rows) +
            "\n\n`ate_m`/`rte_m`: RoNIN element-wise RMSE (m); `*_euclid_m`: Euclidean RMSE (m); `pde`: m/m.")
    s.rec.log(f"/{seq}/metrics", s.rr.TextDocument(text, media_type="text/markdown"), static=True)
    channels = [(g, a) for g in ("gyro", "acc") for a in "xyz"]
    for frame_name, key in (("world", "features"), ("device", "imu_device")):
        if key in first:
            tf = first["t_features"]
            for j, (group, axis) in enumerate(channels):
                _log_series(s, f"/{seq}/imu/{frame_name}/{group}/{axis}", tf, np.arange(len(tf)), first[key][:, j])


def _log_model(s, run: run_view.RunView, label: str, seqs: list[str]) -> None:
    log_health(s, run.health, label)
    x = run_view.x_grid()
    for name, layer in chebykan_layers(run.model):
        learned = run_view.activation_curves(layer, x)["mean"]
        strips = [np.stack([x, -c], 1).astype(np.float32) for c in learned]
        s.rec.log(f"/model/{label}/chebykan/{name}/learned", s.rr.LineStrips2D(strips, radii=[0.02]), static=True)
        if run.init_model is not None:
            init_layer = dict(chebykan_layers(run.init_model))[name]
            init = run_view.activation_curves(init_layer, x)["mean"]
            s.rec.log(f"/model/{label}/chebykan/{name}/init",
                    s.rr.LineStrips2D([np.stack([x, -c], 1).astype(np.float32) for c in init], colors=[(128, 128, 128)],
                                    radii=[0.01]), static=True)
    layers = chebykan_layers(run.model)
    if not layers:
        return  # a baseline: no learned activations, no EKSA
    _log_epochs(s, run, label)
    from ckanio.explain.kan.inspection import KanEdges
    edges = KanEdges.of_run(run.path, run.model, run.predictions, run.window)
    for name, score in edges.scores.items():  # edge importance (ckanio/explain/kan/edges.py), output x input
        s.rec.log(f"/model/{label}/chebykan/{name}/importance",
                  s.rr.Tensor(score.astype(np.float32), dim_names=["output", "input"]), static=True)
    basis = run_view.basis_curves(layers[0][1].degree, x)
    s.rec.log(f"/model/{label}/chebykan/basis", s.rr.LineStrips2D([np.stack([x, -b], 1).astype(np.float32) for b in basis],
                                                              labels=[f"T{i}" for i in range(len(basis))], radii=[0.02]),
            static=True)
    for seq in seqs:
        pred = run.predictions[seq]
        for k in run_view.chosen_windows(pred):
            maps = run_view.eksa_maps(run.model, run.window_input(seq, k))
            if maps is None:
                break
            for kind, arr in zip(("approx", "exact"), maps):
                s.rec.log(f"/model/{label}/eksa/{seq}/w{k:05d}/{kind}", s.rr.Tensor(arr.astype(np.float32), dim_names=["query", "key"]),
                        static=True)
            words = attention_stats.label(attention_stats.summarize(maps[0]))
            s.rec.log(f"/model/{label}/eksa/{seq}/w{k:05d}/diagnostic",
                      s.rr.TextDocument(f"kernel {run.model.eksa.kernel}: {words}"), static=True)


def _log_epochs(s, run: run_view.RunView, label: str) -> None:
    """RUN/epochs.h5 on an ``epoch`` timeline: losses, each layer's mean activation curves and importance."""
    from ckanio.explain.kan.snapshots import read_snapshots
    snap = read_snapshots(run.path)
    if snap is None:
        return
    epochs, grid = snap["epoch"], snap["grid"]
    for key in ("val_loss", "train_loss"):
        path = f"/model/{label}/training/{key}"
        s.rec.log(path, s.rr.SeriesLines(names=[key]), static=True)
        s.rec.send_columns(path, indexes=[s.rr.TimeColumn("epoch", sequence=epochs)],
                           columns=s.rr.Scalars.columns(scalars=np.asarray(snap[key], np.float64)))
    from rerun.encodings import TensorData

    at_epoch = [s.rr.TimeColumn("epoch", sequence=epochs)]
    for name, _ in chebykan_layers(run.model):
        curves = np.asarray(snap[f"{name}/curves"], np.float32)      # (E, C_in, G)
        strips = [np.stack([grid, -c], 1).astype(np.float32) for per_epoch in curves for c in per_epoch]
        s.rec.send_columns(f"/model/{label}/epochs/{name}/curves", indexes=at_epoch,
                           columns=s.rr.LineStrips2D.columns(strips=strips, radii=[0.02] * len(strips))
                           .partition([curves.shape[1]] * len(epochs)))
        for i, e in enumerate(epochs):  # a tensor per row (Rerun's tensors do not batch)
            s.rec.send_columns(f"/model/{label}/epochs/{name}/importance",
                               indexes=[s.rr.TimeColumn("epoch", sequence=[int(e)])],
                               columns=s.rr.Tensor.columns(data=TensorData(
                                   array=np.asarray(snap[f"{name}/importance"][i], np.float32),
                                   dim_names=["output", "input"])))


def recording_id(runs: list[run_view.RunView]) -> str:
    """Deterministic: the same runs give the same recording id (so re-recording is identical)."""
    h = hashlib.sha256()
    for r in runs:
        h.update((r.path / "config.json").read_bytes())
        h.update((r.path / "metrics.csv").read_bytes())
    return str(uuid.UUID(h.hexdigest()[:32]))


def write_recording(run_paths: list[Path], out: Path, quiet: bool = False, full_rate: bool = False) -> Path:
    """Load the runs, log everything, and write ``out`` atomically (nothing left on failure)."""
    import rerun as rr


    runs = [run_view.RunView.load(p) for p in run_paths]
    labels = labels_for(runs)
    seqs = sorted(set.intersection(*[set(r.sequences()) for r in runs]))
    if not seqs:
        raise CkanioError("the runs share no test sequence; record them separately")
    out = Path(out)
    tmp = out.with_name(out.name + ".tmp")
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id(runs), send_properties=False)
    rec.set_log_time_enabled(False)  # a file of a run is the same file every time: no wall-clock timeline,
    rec.set_log_tick_enabled(False)  # and everything on a timeline goes through send_columns with its own index
    sink = _Sink(rec, rr, {k: (1 << 62 if full_rate else v) for k, v in DEFAULT_LIMITS.items()})
    try:
        rec.save(tmp, default_blueprint=build_blueprint(seqs, labels, runs))
        bar = Progress("record", len(seqs) + len(runs), "item", quiet)
        for i, seq in enumerate(seqs):
            _log_sequence(sink, seq, runs, labels)
            bar.update(i + 1)
        for k, (run, label) in enumerate(zip(runs, labels)):
            _log_model(sink, run, label, seqs)
            bar.update(len(seqs) + k + 1)
        rec.flush()
        rec.disconnect()
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()
    return out
