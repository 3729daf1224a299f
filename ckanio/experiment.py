"""One training + evaluation run, end to end, into a run folder:

    dataset files -> ImuSequence -> split -> windows -> model -> train -> velocity
    -> trajectory -> metrics -> sessions/<run>/

``run_experiment`` validates every input before it creates anything, so bad data leaves no
folder behind. ``evaluate_run`` re-scores a finished run from its folder alone.
"""

from __future__ import annotations

import platform
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from ckanio import distributed as dist
from ckanio.data.dataset import DataSpec, ensure_synthetic, load_dataset
from ckanio.data.synthetic.generate import SynthConfig
from ckanio.data.windows import WindowConfig, WindowSet, require_window, split_sequences
from ckanio.errors import CkanioError, RunError
from ckanio.evaluate import evaluate_model, per_sequence_windows, trivial_baselines, write_results
from ckanio.models.registry import create_model
from ckanio.progress import Progress, log
from ckanio.runs import CHECKPOINT, CHECKPOINT_LAST, CONFIG, atomic_write_json, load_model, read_config
from ckanio.train import TrainConfig, pick_device, train


@dataclass
class SyntheticSpec:
    """What to generate when the data spec is ``synthetic:PATH`` and PATH holds no such dataset."""
    n_sequences: int = 30
    seed: int = 0
    duration_s: float = 120.0


@dataclass
class ExperimentConfig:
    data: str = "synthetic:sessions/_data/synthetic-default"
    """Dataset spec KIND:PATH (see ckanio.data.dataset)."""
    model: str = "ckanio"
    """Registry name."""
    model_args: dict = field(default_factory=dict)
    """Extra factory arguments (in_channels, out_dim and window are filled in from the data)."""
    windows: WindowConfig = field(default_factory=WindowConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    split_seed: int = 0
    synthetic: SyntheticSpec = field(default_factory=SyntheticSpec)

    @staticmethod
    def from_dict(d: dict) -> "ExperimentConfig":
        return ExperimentConfig(data=d["data"]["spec"], model=d["model"]["name"], model_args=d["model"]["args"],
                                windows=WindowConfig(**d["windows"]), train=TrainConfig(**d["train"]),
                                split_seed=d["data"]["split_seed"], synthetic=SyntheticSpec(**d["data"]["synthetic"]))


def versions() -> dict:
    import h5py
    import torch

    import ckanio
    return {"ckanio": ckanio.__version__, "python": platform.python_version(), "torch": torch.__version__,
            "numpy": np.__version__, "h5py": h5py.__version__}


def prepare_sequences(cfg: ExperimentConfig, quiet: bool = False):
    """Generate (if synthetic and not cached), read and validate the dataset; returns sequences."""
    spec = DataSpec.parse(cfg.data)
    if spec.kind == "synthetic":
        s = cfg.synthetic
        bar = Progress("generate synthetic", s.n_sequences, "seq", quiet)
        ensure_synthetic(Path(spec.path), s.n_sequences, s.seed, SynthConfig(duration_s=s.duration_s),
                         lambda i, n: bar.update(i))
    bar = Progress("read dataset", 1, "seq", quiet)
    return load_dataset(spec, progress=lambda i, n: (setattr(bar, "total", n), bar.update(i)))


def run_experiment(cfg: ExperimentConfig, run_dir: Path, resume: bool = False, quiet: bool = False) -> dict:
    """Train and evaluate; everything lands in ``run_dir``. Returns the metrics summary."""
    run_dir = Path(run_dir)
    dist.init_from_env(pick_device(cfg.train.device))  # under torchrun: every rank runs this function
    if resume:
        cfg = ExperimentConfig.from_dict(read_config(run_dir))
    elif (run_dir / CHECKPOINT_LAST).exists() or (run_dir / CONFIG).exists():
        raise RunError(run_dir, "already holds a run; pass --resume to continue it or choose another --out")
    dist.barrier()  # every rank has checked before rank 0 writes
    quiet = quiet or not dist.is_main()
    t_start = time.monotonic()
    if dist.is_main():  # rank 0 generates a missing synthetic dataset; the others then read it
        sequences = prepare_sequences(cfg, quiet)
    dist.barrier()
    if not dist.is_main():
        sequences = prepare_sequences(cfg, quiet)
    split = split_sequences([s.name for s in sequences], cfg.split_seed)
    by_name = {s.name: s for s in sequences}
    parts = {k: [by_name[n] for n in names] for k, names in split.items()}
    torch.manual_seed(cfg.train.seed)  # the initial weights are part of the seeded run
    args = {"in_channels": 6, "out_dim": cfg.windows.target_dim, "window": cfg.windows.window, **cfg.model_args}
    try:
        model = create_model(cfg.model, **args)
    except (KeyError, TypeError, ValueError) as e:
        raise CkanioError(f"model '{cfg.model}': {e}") from None
    if cfg.train.protocol == "sequence":  # trained per frame: a window's velocity is its frames' mean
        if not hasattr(model, "forward_frames"):
            raise CkanioError(f"model '{cfg.model}': protocol 'sequence' trains per-frame models only (ronin-lstm, ronin-tcn)")
        args["readout"] = model.readout = "mean"
    cfg.windows.history = getattr(model, "context_windows", 1)  # RNIN reads a sequence of windows
    train_windows = cfg.windows
    if cfg.train.protocol == "sequence":  # RoNIN's LSTM/TCN protocol; validation keeps the uniform windows
        train_windows = replace(cfg.windows, window=cfg.train.seq_window, stride=cfg.train.seq_stride, frame_targets=True)
    train_set, val_set = WindowSet(parts["train"], train_windows), WindowSet(parts["val"], cfg.windows)
    for seq in parts["test"]:  # before anything is written
        require_window(seq, cfg.windows.window)
    if hasattr(model, "set_input_stats"):
        model.set_input_stats(*train_set.channel_stats())
    n_params = sum(p.numel() for p in model.parameters())
    log(f"{cfg.model}: {n_params:,} parameters; {len(train_set):,} train / {len(val_set):,} val windows; "
        f"split {len(parts['train'])}/{len(parts['val'])}/{len(parts['test'])} sequences", quiet)

    run_dir.mkdir(parents=True, exist_ok=True)
    config = {
        "model": {"name": cfg.model, "args": args, "n_parameters": n_params},
        "data": {"spec": cfg.data, "split_seed": cfg.split_seed, "split": split, "synthetic": asdict(cfg.synthetic),
                 "train_mean_speed_m_s": mean_speed(train_set)},
        "windows": cfg.windows.to_dict(), "train": cfg.train.to_dict(), "seed": cfg.train.seed,
        "versions": versions(), "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    config["processes"] = dist.world_size()
    if not resume and dist.is_main():
        atomic_write_json(run_dir / CONFIG, config)
    history = train(model, cfg.model, args, train_set, val_set, cfg.train, run_dir, resume=resume, quiet=quiet)
    if not dist.is_main():  # rank 0 evaluates
        dist.barrier()
        return {}
    summary = evaluate_run(run_dir, parts["test"], quiet=quiet)
    summary["train_seconds"] = float(sum(h["seconds"] for h in history))
    summary["wall_seconds"] = time.monotonic() - t_start
    summary["processes"] = dist.world_size()
    atomic_write_json(run_dir / "metrics.json", summary)
    dist.barrier()
    return summary


def mean_speed(windows: WindowSet) -> float:
    """Mean horizontal speed of the windows' targets, m/s (the straight-line baseline's speed)."""
    return float(np.mean(np.linalg.norm(windows.targets[:, :2], axis=1)))


def evaluate_run(run_dir: Path, sequences=None, quiet: bool = False, device: str = "auto") -> dict:
    """Score the best checkpoint of a run on its test split (read from config.json when not given)."""
    run_dir = Path(run_dir)
    config = read_config(run_dir)
    cfg = ExperimentConfig.from_dict(config)
    if sequences is None:
        sequences = load_dataset(DataSpec.parse(cfg.data), names=config["data"]["split"]["test"])
    model = load_model(run_dir, CHECKPOINT)
    windows = per_sequence_windows(sequences, cfg.windows)
    results = evaluate_model(model, sequences, cfg.windows, device=device, quiet=quiet, windows=windows)
    extra = {"model": cfg.model, "data": cfg.data}
    speed = config["data"].get("train_mean_speed_m_s")
    if speed is None:  # runs made before config.json recorded it: read the training split again
        train_seqs = load_dataset(DataSpec.parse(cfg.data), names=config["data"]["split"]["train"])
        speed = mean_speed(WindowSet(train_seqs, cfg.windows))
    extra["baselines"] = trivial_baselines(sequences, cfg.windows, speed, windows)
    extra["baseline_mean_speed_m_s"] = speed
    return write_results(run_dir, results, extra)
