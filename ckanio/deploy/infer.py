"""Inference with a trained run on new data, through the same readers and windows as training.

    infer_dataset(run, "ronin:/new/walks", out, backend)  -> out/ (a run-like folder the viewer opens)
    infer_stream(run, samples, out_csv, backend)          -> a trajectory CSV from raw IMU, bounded memory
    score_walks(run, "oxiod:/real/walks", names)          -> per-walk metrics in memory (nothing written), with
                                                             heading_fusion_s those of heading fusion beside them,
                                                             with rotations=K the run read at K turns about gravity

A dataset in a public layout has ground truth, so its folder gets metrics as an evaluation would;
``out`` holds config.json (the source run's, with ``data`` naming the new walks, all of them the
"test" split, and an ``inference`` block), checkpoint.pt (copied: the viewer looks inside the
model), predictions.h5 and metrics.csv/json. A raw IMU stream (ckanio/deploy/streaming.py) has no
ground truth: its output is the estimated trajectory only, t, vx, vy, x, y per window.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from ckanio.config.experiment import ExperimentConfig
from ckanio.data.dataset import DataSpec, load_dataset
from ckanio.deploy.backends import Backend, auto_backend, resolve_backend
from ckanio.deploy.streaming import StreamingOdometry
from ckanio.eval.evaluate import (
    evaluate_model,
    per_sequence_windows,
    sequence_result,
    trivial_baselines,
    write_results,
)
from ckanio.eval.heading_fusion import Hold, check_time_constant
from ckanio.storage.atomic import atomic_text, atomic_write_bytes, atomic_write_json
from ckanio.storage.ownership import check_output_dir, claim_dir
from ckanio.storage.run_folder import CHECKPOINT, CONFIG, load_model, read_config
from ckanio.utils.errors import OutputError, RunError
from ckanio.utils.progress import Progress, log


def _backend(run: Path, model, name: str, n_batches: int, batch: int) -> tuple[Backend, str]:
    concrete, why = auto_backend(name, n_batches)
    return Backend(model, concrete, batch, onnx_path=Path(run) / "export" / "model.onnx"), why


def infer_dataset(run: Path, data: str, out: Path, backend: str = "auto", quiet: bool = False,
                  heading_fusion_s: Hold | None = None) -> dict:
    """Predict every sequence of ``data`` with the run's best model into the run-like folder ``out``;
    ``heading_fusion_s``: walk its speeds along the phone's heading (ckanio/eval/heading_fusion.py), recorded in the
    folder's config.json (``inference.heading_fusion_s``: another method, ckanio/study/identity.py)."""
    check_time_constant(heading_fusion_s)
    run, out = Path(run), Path(out)
    config = read_config(run)
    cfg = ExperimentConfig.from_dict(config, str(run / CONFIG))
    if (out / CONFIG).exists():
        raise RunError(out, "already holds a run; choose another --out")
    check_output_dir(out, "run")
    resolve_backend(backend, 0)
    model = load_model(run, CHECKPOINT)
    spec = DataSpec.parse(data)
    sequences = load_dataset(spec, rate_hz=cfg.windows.rate_hz)
    windows = per_sequence_windows(sequences, cfg.windows)
    batch = max(1, 1024 // cfg.windows.history)
    runner, why = _backend(run, model, backend, sum(-(-len(w) // batch) for w in windows), batch)
    log(f"infer {len(sequences)} sequence(s) with {cfg.model}, backend {runner.name} ({why})", quiet)
    t0 = time.monotonic()
    results = evaluate_model(model, sequences, cfg.windows, device="cpu", quiet=quiet, windows=windows, backend=runner,
                             heading_fusion_s=heading_fusion_s)
    seconds = time.monotonic() - t0
    names = [s.name for s in sequences]
    claim_dir(out, "run")
    new = {**config, "data": {**config["data"], "spec": str(spec), "split": {"train": [], "val": [], "test": names}},
           "inference": {"source_run": str(run.resolve()), "backend": runner.name, "seconds": seconds,
                         "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                         **({"heading_fusion_s": heading_fusion_s} if heading_fusion_s is not None else {})}}
    atomic_write_json(out / CONFIG, new)
    atomic_write_bytes(out / CHECKPOINT, (run / CHECKPOINT).read_bytes())
    speed = config["data"].get("train_mean_speed_m_s", 1.0)
    extra = {"model": cfg.model, "data": str(spec), "backend": runner.name, "inference_seconds": seconds,
             "baselines": trivial_baselines(sequences, cfg.windows, speed, windows), "baseline_mean_speed_m_s": speed}
    return write_results(out, results, extra)


def score_walks(run: Path, data: str, names: list[str] | None = None,
                heading_fusion_s: Hold | None = None, quiet: bool = True, rotations: int = 1,
                mirrors: bool = False) -> list[dict]:
    """The run's best model on some walks of ``data``, in memory: per walk its name, duration and metrics,
    with standing still's (zero velocity) beside them as ``zero_velocity``; with ``heading_fusion_s`` also the metrics
    of its speeds along the phone's heading as ``heading_fusion`` (ckanio/eval/heading_fusion.py; the same model
    pass); ``rotations`` K > 1: the model read at K turns about gravity (ckanio/models/ensemble.py, what ``workbench
    ensemble RUN --rotations K`` writes as a folder; K forward passes a window), each turn also mirrored where
    ``mirrors`` (2K); ``quiet=False`` shows the walks' progress. Writes nothing."""
    from ckanio.models.ensemble import EnsembleModel, check_turn_count
    check_turn_count(rotations)                         # 1 reads the model once
    run = Path(run)
    config = read_config(run)
    cfg = ExperimentConfig.from_dict(config, str(run / CONFIG))
    model = load_model(run, CHECKPOINT)
    if rotations > 1 or mirrors:
        model = EnsembleModel([model], rotations, mirrors).eval()
    sequences = load_dataset(data, names=names, rate_hz=cfg.windows.rate_hz)
    windows = per_sequence_windows(sequences, cfg.windows)
    results = evaluate_model(model, sequences, cfg.windows, device="cpu", quiet=quiet, windows=windows,
                             heading_fusion_s=heading_fusion_s)
    out = []
    for seq, w, r in zip(sequences, windows, results):
        still = sequence_result(seq, w, np.zeros_like(w.targets))["metrics"]
        row = {"name": r["name"], "duration_s": seq.duration_s, "metrics": r["metrics"], "zero_velocity": still}
        if heading_fusion_s is not None:  # the model's own directions, and the fused ones it integrated
            row["heading_fusion"], row["metrics"] = r["metrics"], sequence_result(seq, w, r["v_model"])["metrics"]
        out.append(row)
    return out


def infer_stream(run: Path, samples: Iterable, out_csv: Path | None = None, backend: str = "torch",
                 quiet: bool = False, on_estimate: Callable | None = None, where: str = "stream",
                 heading_fusion_s: Hold | None = None) -> int:
    """Run the streaming estimator over ``samples`` ((t, gyro, acc, q) tuples, e.g. read_imu_csv) in bounded
    memory: each window's estimate is written as it comes (t, v..., p... rows to ``<out_csv>.tmp``, renamed onto
    ``out_csv`` at the end, removed if the stream fails) and handed to ``on_estimate``; nothing is kept. The stream
    follows the run's rate rule (ckanio/deploy/stream_rate.py: resampled up, refused above the run's rate; ``where``
    names the stream in that error); ``heading_fusion_s``: the speeds along the phone's heading, causally as in batch
    (ckanio/eval/heading_fusion.py HoldFilter). Returns the number of window estimates."""
    check_time_constant(heading_fusion_s, stream=True)
    run = Path(run)
    config = read_config(run)
    cfg = ExperimentConfig.from_dict(config, str(run / CONFIG))
    if out_csv is not None and Path(out_csv).exists():
        raise OutputError(out_csv, "exists; choose another --out (nothing was written)")
    model = load_model(run, CHECKPOINT)
    runner = Backend(model, resolve_backend(backend, 0), 1, onnx_path=run / "export" / "model.onnx")
    odo = StreamingOdometry(model, cfg.windows.window, cfg.windows.stride, cfg.windows.history,
                            cfg.windows.remove_gravity, backend=runner, forward_axis=cfg.windows.forward_axis,
                            device_heading=cfg.windows.device_heading, heading_fusion_s=heading_fusion_s,
                            amplitude_horizon_s=cfg.windows.amplitude_horizon_s, rate_hz=cfg.windows.rate_hz or 200.0,
                            amplitude_axes=cfg.windows.amplitude_axes)
    bar = Progress("stream", 1, "win", quiet)
    axes = "xyz"[:cfg.windows.target_dim]
    header = "t," + ",".join(f"v{a}" for a in axes) + "," + ",".join(axes) + "\n"
    n = 0
    with contextlib.ExitStack() as stack:
        f = stack.enter_context(atomic_text(Path(out_csv))) if out_csv is not None else None
        if f is not None:
            f.write(header)
        from ckanio.deploy.stream_rate import at_rate
        for t, gyro, acc, q in at_rate(samples, cfg.windows.rate_hz, where):
            for e in odo.push(t, gyro, acc, q):
                n += 1
                if f is not None:
                    f.write(",".join(f"{x:.6f}" for x in np.concatenate([[e.t], e.v, e.p])) + "\n")
                if on_estimate is not None:
                    on_estimate(e)
        bar.update(1, f"{n} windows")
    return n
