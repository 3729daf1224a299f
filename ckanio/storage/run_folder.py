"""The run folder contract, ``sessions/<run>/`` (other tools read only this):

- ``.ckanio``          the marker that says ckanio created this folder (ckanio/storage/ownership.py)
- ``config.json``      plain JSON, versioned (``format_version``; ckanio/config/experiment.py migrates older ones):
                       model {name, args}, data {spec, split_seed, split}, windows, train, seed, versions
- ``checkpoint.pt``    best model on validation: {model, model_args, state_dict, epoch, val_loss};
                       rebuilds with ``load_model`` (torch.load weights_only=True)
- ``checkpoint_last.pt`` the latest epoch with optimizer/scheduler/RNG state, for ``--resume``
- ``history.csv``      one row per epoch: epoch, train_loss, val_loss, lr, seconds, compiled (0/1),
                       compile_seconds (the time torch.compile added to the epoch's first step)
- ``predictions.h5``   one group per test sequence; datasets
                         t (M,) s; p_gt, p_pred (M, D) m, world frame (D = 2: x-y);
                         t_window (K,) s at window centres; v_gt, v_pred (K, D) m/s;
                         window_start (K,) start frame of each window in ``features``;
                         t_features (N,) s and features (N, 6) float32, the model input
                         [gyro_world rad/s, acc_world m/s^2] of the whole sequence;
                         imu_device (N, 6) float32, the raw calibrated [gyro, acc] in the device frame;
                         frame_heading, frame_det (K,) for a model in the canonical frame: the angle of
                         its frame's first axis in the world (rad), +1 rotation / -1 mirror
- ``checkpoint_init.pt`` the model before training (to show how activations moved)
- ``evaluations/<backend>__<data>/``  each ``workbench eval`` (metrics.json, metrics.csv, predictions.h5,
                       evaluation.json): never read as the run's result, never written over it
- ``health.h5``        training health every ``health_every`` steps: per-layer gradient norm, update/weight ratio,
                       activation statistics, tanh saturation, Chebyshev order energy (ckanio/explain/health.py)
- ``metrics.csv``      one row per test sequence: sequence, ate_m, rte_m, pde, ate_euclid_m, rte_euclid_m, ...
- ``metrics.json``     summary: means over sequences, the conventions, trivial baselines

Every file is written to ``<name>.tmp`` and renamed into place, so a crash never leaves a
half-written file under the real name.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import torch

from ckanio.models.registry import create_model
from ckanio.storage.atomic import atomic_h5
from ckanio.utils.errors import DataError, RunError

CONFIG, CHECKPOINT, CHECKPOINT_LAST, CHECKPOINT_INIT = "config.json", "checkpoint.pt", "checkpoint_last.pt", "checkpoint_init.pt"
HISTORY, PREDICTIONS, METRICS_CSV, METRICS_JSON = "history.csv", "predictions.h5", "metrics.csv", "metrics.json"


def _require(path: Path) -> Path:
    if not path.is_file():
        raise RunError(path, "missing from the run folder")
    return path


def read_json(path: Path) -> dict:
    try:
        return json.loads(_require(path).read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise RunError(path, f"corrupt JSON ({e})") from None


def read_config(run: Path) -> dict:
    """config.json of a run, migrated to the current format (ckanio.config.experiment.migrate)."""
    from ckanio.config.experiment import migrate

    run = Path(run)
    if not run.is_dir():
        raise RunError(run, "run folder does not exist")
    return migrate(read_json(run / CONFIG), str(run / CONFIG))


def run_data(run: Path, config: dict | None = None) -> str:
    """Where a run's data is now, as a spec: the spec as given when its path exists from here, else the
    absolute path recorded when the run was planned (``data.resolved``). A DataError naming both when neither
    exists (the dataset moved: pass its new place where the command takes --data)."""
    from ckanio.data.dataset import DataSpec

    config = config if config is not None else read_config(run)
    given = config["data"]["spec"]
    recorded = config["data"].get("resolved")
    for spec in (given, recorded):
        if spec and Path(DataSpec.parse(spec).path).exists():
            return spec
    where = f" (recorded as {recorded})" if recorded and recorded != given else ""
    raise DataError(Path(run) / CONFIG, f"the run's data {given}{where} is not found from {Path.cwd()}; "
                                        "it was moved or deleted")


def run_data_identity(run: Path, config: dict) -> str:
    """The identity of a run's data (ckanio.data.dataset.dataset_identity) wherever it is now; when it is gone,
    the absolute path recorded when the run was planned."""
    from ckanio.data.dataset import dataset_identity, resolved_spec

    try:
        return dataset_identity(run_data(run, config))
    except DataError:
        return config["data"].get("resolved") or resolved_spec(config["data"]["spec"])


EVALUATIONS = "evaluations"
"""RUN/evaluations/: one folder per ``workbench eval`` (backend and data), never read as the run's result."""


def evaluation_dir(run: Path, evaluation: str | None = None) -> Path:
    """The folder holding a run's scores (metrics.json, metrics.csv, predictions.h5): the run itself (the evaluation
    training wrote) or, with ``evaluation``, RUN/evaluations/<evaluation>/ (``workbench eval``); a RunError listing
    the run's evaluations when it has no such one."""
    run = Path(run)
    if not evaluation:
        return run
    source = run / EVALUATIONS / evaluation
    if not (source / METRICS_CSV).is_file():
        have = sorted(p.name for p in (run / EVALUATIONS).iterdir() if p.is_dir()) if (run / EVALUATIONS).is_dir() else []
        raise RunError(run, f"has no evaluation {evaluation!r} (it has: {', '.join(have) or 'none'}; "
                            "`workbench eval RUN --backend B [--data D]` writes one)")
    return source


def scored_data_identity(run: Path, config: dict, source: Path) -> str:
    """The identity of the data a run's scores in ``source`` (evaluation_dir) were made on: the run's own data, or
    the dataset ``workbench eval --data`` scored (recorded in that evaluation's metrics.json)."""
    run, source = Path(run), Path(source)
    summary = read_json(source / METRICS_JSON) if source != run and (source / METRICS_JSON).is_file() else {}
    if summary.get("data") and summary["data"] != config["data"]["spec"]:
        from ckanio.data.dataset import dataset_identity
        try:
            return dataset_identity(summary["data"])
        except Exception:  # noqa: BLE001 - the dataset is gone: its spec as recorded still names it
            return str(summary["data"])
    return run_data_identity(run, config)


def load_checkpoint(path: Path) -> dict:
    try:
        return torch.load(_require(path), map_location="cpu", weights_only=True)
    except RunError:
        raise
    except Exception as e:  # torch raises many types for a corrupt zip/pickle
        raise RunError(path, f"corrupt checkpoint ({e.__class__.__name__}: {str(e).splitlines()[0][:120]})") from None


def model_from_checkpoint(ckpt: dict, path: Path) -> torch.nn.Module:
    try:
        model = create_model(ckpt["model"], **ckpt["model_args"])
        model.load_state_dict(ckpt["state_dict"])
    except (KeyError, RuntimeError, TypeError) as e:
        raise RunError(path, f"checkpoint does not rebuild its model ({e.__class__.__name__}: {e})") from None
    return model.eval()


def load_model(run: Path, which: str = CHECKPOINT) -> torch.nn.Module:
    """Rebuild the best (or ``which``) model of a run, in eval mode, on the CPU."""
    path = Path(run) / which
    return model_from_checkpoint(load_checkpoint(path), path)


PREDICTION_KEYS = ("t", "p_gt", "p_pred", "t_window", "v_gt", "v_pred")
OPTIONAL_PREDICTION_KEYS = ("window_start", "t_features", "features", "imu_device", "frame_heading", "frame_det",
                            "v_model", "heading_hold")
"""``v_model`` and ``heading_hold``: an evaluation with heading fusion (ckanio/eval/heading_fusion.py) keeps the model's
own window velocities and the hold beside the fused ``v_pred`` it integrated."""


def write_predictions(run: Path, results: list[dict]) -> None:
    """``results``: dicts with name, t, p_gt, p_pred, t_window, v_gt, v_pred (see module doc)."""
    with atomic_h5(Path(run) / PREDICTIONS) as f:
        f.attrs["frame"] = "world (gravity-aligned, z up); positions m, velocities m/s, times s"
        for r in results:
            g = f.create_group(r["name"])
            for key in PREDICTION_KEYS + OPTIONAL_PREDICTION_KEYS:
                if key in r:
                    g.create_dataset(key, data=np.asarray(r[key]))


def read_predictions(run: Path) -> dict[str, dict[str, np.ndarray]]:
    """predictions.h5 -> {sequence: {t, p_gt, p_pred, t_window, v_gt, v_pred}}."""
    import h5py

    path = _require(Path(run) / PREDICTIONS)
    try:
        with h5py.File(path, "r") as f:
            out = {name: {k: np.asarray(g[k][()]) for k in g} for name, g in f.items()}
    except (OSError, KeyError, ValueError, AttributeError, RuntimeError) as e:
        raise RunError(path, f"corrupt predictions file ({e.__class__.__name__}: {e})") from None
    for name, arrays in out.items():
        missing = [k for k in PREDICTION_KEYS if k not in arrays]
        if missing:
            raise RunError(path, f"sequence '{name}' lacks {', '.join(missing)}")
    if not out:
        raise RunError(path, "holds no test sequences")
    return out


def read_metrics(run: Path) -> list[dict]:
    path = _require(Path(run) / METRICS_CSV)
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows or "sequence" not in rows[0]:
        raise RunError(path, "no 'sequence' column")
    return [{k: (v if k == "sequence" else float(v)) for k, v in r.items()} for r in rows]


def read_history(run: Path) -> list[dict]:
    """RUN/history.csv as one dict per epoch (numbers as floats; empty cells as NaN), [] where the file is absent."""
    path = Path(run) / HISTORY
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if rows and not {"epoch", "val_loss"} <= set(rows[0]):
        raise RunError(path, "no 'epoch' and 'val_loss' columns")
    return [{k: float(v) if v not in ("", None) else float("nan") for k, v in r.items()} for r in rows]
