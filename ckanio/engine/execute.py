"""One training + evaluation run, end to end, into a run folder:

    dataset files -> ImuSequence -> split -> windows -> model -> train -> velocity
    -> trajectory -> metrics -> sessions/<run>/

``run_experiment`` = ``execute(resolve(...))``: ckanio/engine/plan.py checks everything and writes
nothing; ``execute`` is the only code here that writes, so a bad request leaves no folder
behind. ``evaluate_run`` re-scores a finished run from its folder alone.
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np
import torch

from ckanio.config.experiment import FORMAT_VERSION, ExperimentConfig
from ckanio.data.dataset import DataSpec, load_dataset
from ckanio.data.windows import WindowSet
from ckanio.deploy.backends import Backend, auto_backend, resolve_backend
from ckanio.engine import distributed as dist
from ckanio.engine.plan import RunPlan, init_provenance, resolve
from ckanio.engine.trainer import train
from ckanio.eval.evaluate import (
    evaluate_model,
    per_sequence_windows,
    trivial_baselines,
    write_results,
)
from ckanio.eval.heading_fusion import WORDS, Hold, check_time_constant, hold_name
from ckanio.explain import attention_stats
from ckanio.storage.atomic import atomic_write_json
from ckanio.storage.ownership import claim_dir
from ckanio.storage.run_folder import (
    CHECKPOINT,
    CONFIG,
    EVALUATIONS,
    load_model,
    read_config,
    run_data,
)
from ckanio.utils.arrays import evenly_spaced
from ckanio.utils.device import pick_device
from ckanio.utils.errors import UsageError
from ckanio.utils.progress import Progress, log


def versions() -> dict:
    import h5py
    import torch

    import ckanio
    return {"ckanio": ckanio.__version__, "python": platform.python_version(), "torch": torch.__version__,
            "numpy": np.__version__, "h5py": h5py.__version__}


VALIDATION_JSON = "validation.json"
"""What a validation-only run (LR tuning) writes instead of metrics.json: its best validation loss."""


def run_experiment(cfg: ExperimentConfig, run_dir: Path, resume: bool = False, quiet: bool = False,
                   observer=None, validate_only: bool = False) -> dict:
    """Train and evaluate; everything lands in ``run_dir``. Returns the metrics summary. ``observer``
    (optional): an object with ``start(plan)`` and ``epoch(epoch, row, model)``, told about every epoch
    on rank 0 (workbench's live stream); it never changes what is trained or written. ``validate_only``
    (LR tuning): train and validate, never read the test split; writes validation.json."""
    bar = Progress("read dataset", 1, "seq", quiet)
    plan = resolve(cfg, Path(run_dir), resume, progress=lambda i, n: (setattr(bar, "total", n), bar.update(i)))
    return execute(plan, quiet, observer, validate_only)


def execute(plan: RunPlan, quiet: bool = False, observer=None, validate_only: bool = False) -> dict:
    """Write the run folder, train, evaluate. Under torchrun every rank runs this; rank 0 writes."""
    cfg, run_dir = plan.cfg, plan.run_dir
    dist.init_from_env(pick_device(cfg.train.device))
    quiet = quiet or not dist.is_main()
    t_start = time.monotonic()
    log(f"{cfg.model}: {plan.n_parameters:,} parameters; {len(plan.train_set):,} train / {len(plan.val_set):,} val "
        f"windows; split {len(plan.parts['train'])}/{len(plan.parts['val'])}/{len(plan.parts['test'])} sequences",
        quiet)
    if dist.is_main() and not plan.resume:
        claim_dir(run_dir, "run")
        atomic_write_json(run_dir / CONFIG, {
            "format_version": FORMAT_VERSION,
            "model": {"name": cfg.model, "args": plan.model_args, "n_parameters": plan.n_parameters},
            "data": {"spec": cfg.data, "resolved": plan.data_resolved, "split_seed": cfg.split_seed, "split": plan.split,
                     "train_mean_speed_m_s": mean_speed(plan.train_set)},
            "windows": cfg.windows.to_dict(), "train": cfg.train.to_dict(), "seed": cfg.train.seed,
            "versions": versions(), "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "processes": dist.world_size(),
            **({"init_from": init_provenance(cfg.init_from)} if cfg.init_from else {}),
        })
    dist.barrier()
    on_epoch = None
    if observer is not None and dist.is_main():
        observer.start(plan)
        on_epoch = observer.epoch
    history = train(plan.model, cfg.model, plan.model_args, plan.train_set, plan.val_set, cfg.train, run_dir,
                    resume=plan.resume, quiet=quiet, on_epoch=on_epoch)
    if not dist.is_main():  # rank 0 evaluates
        dist.barrier()
        return {}
    if validate_only:
        best = min(history, key=lambda h: h["val_loss"] if np.isfinite(h["val_loss"]) else np.inf)  # diverged: last
        summary = {"best_val_loss": float(best["val_loss"]), "best_epoch": int(best["epoch"]), "lr": cfg.train.lr,
                   "epochs": len(history), "train_seconds": float(sum(h["seconds"] for h in history)),
                   "wall_seconds": time.monotonic() - t_start}
        atomic_write_json(run_dir / VALIDATION_JSON, summary)
        dist.barrier()
        return summary
    summary = evaluate_run(run_dir, plan.parts["test"], quiet=quiet, into_run=True)
    summary["train_seconds"] = float(sum(h["seconds"] for h in history))
    summary["wall_seconds"] = time.monotonic() - t_start
    summary["processes"] = dist.world_size()
    atomic_write_json(run_dir / "metrics.json", summary)
    dist.barrier()
    return summary




def mean_speed(windows: WindowSet) -> float:
    """Mean horizontal speed of the windows' targets, m/s (the straight-line baseline's speed)."""
    return float(np.mean(np.linalg.norm(windows.targets[:, :2], axis=1)))


def evaluation_name(backend: str, data: str | None, heading_fusion_s: Hold | None = None) -> str:
    """RUN/evaluations/<name>: the backend, and the data ("test-split" for the run's own walks, else the dataset's
    folder name and a short hash of its identity, so two datasets of one folder name never share a folder); with heading
    fusion a suffix "__fusion<T>s" or "__fusion<word>" (walk, live, grip; another method's scores, never in the same
    folder as the model's own)."""
    suffix = "" if heading_fusion_s is None else (f"__fusion{hold_name(heading_fusion_s)}"
                                                  + ("" if heading_fusion_s in WORDS else "s"))
    if not data:
        return f"{backend}__test-split{suffix}"
    import hashlib

    from ckanio.data.dataset import dataset_identity
    ident = dataset_identity(data)
    slug = "".join(ch if ch.isalnum() or ch in "-_." else "-" for ch in Path(DataSpec.parse(data).path).name) or "data"
    return f"{backend}__{slug}-{hashlib.sha1(ident.encode()).hexdigest()[:8]}{suffix}"


def evaluate_run(run_dir: Path, sequences=None, quiet: bool = False, device: str = "auto",
                 data: str | None = None, backend: str = "auto", into_run: bool = False,
                 heading_fusion_s: Hold | None = None) -> dict:
    """Score the best checkpoint of a run on its test split (read from config.json when not given).
    ``data`` reads the test walks from another dataset spec (a dataset that moved since training);
    ``backend`` is one of ckanio.deploy.backends.BACKENDS. Writes a new evaluation folder
    RUN/evaluations/<backend>__<data>/ (metrics.json, metrics.csv, predictions.h5, evaluation.json) and never
    changes what training wrote; ``into_run`` (the trainer's own evaluation only) writes into the run itself, the
    evaluation that compare, table, the viewer and analyze read; ``heading_fusion_s``: the model's speeds along the
    phone's heading (ckanio/eval/heading_fusion.py), recorded in evaluation.json and the folder's name. The summary
    names the folder ("written_to")."""
    check_time_constant(heading_fusion_s)
    if heading_fusion_s is not None and into_run:
        raise UsageError("heading fusion is never the run's own evaluation (workbench eval --heading-fusion)")
    run_dir = Path(run_dir)
    config = read_config(run_dir)
    cfg = ExperimentConfig.from_dict(config, str(run_dir / CONFIG))
    model = load_model(run_dir, CHECKPOINT)  # checked before the data is read
    resolve_backend(backend, 0)
    spec = DataSpec.parse(data) if data else None
    if sequences is None:
        spec = spec or DataSpec.parse(run_data(run_dir, config))
        sequences = load_dataset(spec, names=config["data"]["split"]["test"], rate_hz=cfg.windows.rate_hz)
    windows = per_sequence_windows(sequences, cfg.windows)
    name, why = auto_backend(backend, sum(-(-len(w) // 1024) for w in windows))
    dev = pick_device(device)
    runner = Backend(model.to(dev), name, 1024 // cfg.windows.history, dev, run_dir / "export" / "model.onnx",
                     cfg.train.precision)  # the folded inference copy on every backend (ckanio/deploy/fold.py)
    log(f"evaluate with backend {name} ({why})", quiet)
    results = evaluate_model(model, sequences, cfg.windows, device=device, quiet=quiet, windows=windows, backend=runner,
                             heading_fusion_s=heading_fusion_s)
    extra = {"model": cfg.model, "data": str(data or cfg.data), "backend": name,
             **({"heading_fusion_s": heading_fusion_s} if heading_fusion_s is not None else {})}
    speed = config["data"].get("train_mean_speed_m_s")
    if speed is None:  # runs made before config.json recorded it: read the training split again
        train_seqs = load_dataset(spec or DataSpec.parse(run_data(run_dir, config)), names=config["data"]["split"]["train"],
                                     rate_hz=cfg.windows.rate_hz)
        speed = mean_speed(WindowSet(train_seqs, cfg.windows))
    extra["baselines"] = trivial_baselines(sequences, cfg.windows, speed, windows)
    extra["baseline_mean_speed_m_s"] = speed
    diagnostic = eksa_diagnostic(model, windows)
    if diagnostic is not None:
        extra["eksa"] = diagnostic
    if into_run:
        return {**write_results(run_dir, results, extra), "written_to": str(run_dir)}
    return write_evaluation(run_dir, evaluation_name(name, data, heading_fusion_s), results, extra)


def write_evaluation(run_dir: Path, name: str, results: list[dict], extra: dict) -> dict:
    """RUN/evaluations/<name>/, whole or not at all: written into a temporary sibling folder, then moved onto the
    name (an older evaluation of the same name, ours, is replaced)."""
    from ckanio.storage.ownership import claim_dir, is_owned, remove_owned
    from ckanio.utils.errors import OutputError
    final = Path(run_dir) / EVALUATIONS / name
    tmp = final.with_name(f".tmp-{name}")
    if final.exists() and not is_owned(final, "evaluation"):
        raise OutputError(final, "exists and was not written by ckanio's eval; nothing was written")
    remove_owned(tmp, "evaluation")  # our own leftover of an evaluation that died (anything else: refused)
    try:
        claim_dir(tmp, "evaluation")
        summary = write_results(tmp, results, extra)
        atomic_write_json(tmp / "evaluation.json", {"run": str(Path(run_dir).resolve()), "backend": extra["backend"],
                                                    "data": extra["data"], "name": name,
                                                    **({"heading_fusion_s": extra["heading_fusion_s"]}
                                                       if "heading_fusion_s" in extra else {}),
                                                    "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
        remove_owned(final, "evaluation")
        os.replace(tmp, final)
    finally:
        if is_owned(tmp, "evaluation"):
            remove_owned(tmp, "evaluation")
    return {**summary, "written_to": str(final)}


@torch.no_grad()
def eksa_diagnostic(model, windows: list[WindowSet], n_windows: int = 200) -> dict | None:
    """Degeneracy of the model's EKSA maps (ckanio/explain/attention_stats.py) over up to ``n_windows``
    test windows, evenly spaced over all test walks; None for a model without EKSA."""
    eksa = getattr(model, "eksa", None)
    if eksa is None or not hasattr(model, "backbone"):
        return None
    model = model.cpu().eval()
    xs = []
    for ws in windows:
        idx = evenly_spaced(len(ws), max(1, n_windows // len(windows)))
        xs.append(ws.gather(idx)[0])
    x = torch.cat(xs)
    maps, _ = eksa.maps(model.backbone(x).transpose(1, 2))
    stats = attention_stats.summarize(maps.numpy())
    return {"kernel": eksa.kernel, "windows": int(len(x)), **stats, "label": attention_stats.label(stats)}
