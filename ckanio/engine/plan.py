"""Resolve, then execute: one pure step turns a run request into a plan and makes every check.

    resolve(ExperimentConfig, run_dir, resume) -> RunPlan      reads only; raises CkanioError
    ckanio.engine.execute.execute(RunPlan)                          the only code that writes

The checks, in order, each one line naming the file or setting and the problem:
settings (epochs, batch size, lr, windows ... in range), the model (registered; its metadata
allows the loss and protocol; the factory accepts the model arguments), the device, the output
folder (new, empty or ours; an existing run only with ``resume``, and then with the same
settings), the data (spec, layout, every sequence readable and longer than a window, at least
three sequences for the 8:1:1 split, on resume the same split as recorded).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import torch

from ckanio.config.experiment import ExperimentConfig
from ckanio.config.train import VELOCITY_LOSSES, TrainConfig
from ckanio.data.dataset import DataSpec, fixed_test_split, load_dataset, resolved_spec
from ckanio.data.sequence import ImuSequence
from ckanio.data.walk_amplitude import AXES
from ckanio.data.windows import WindowConfig, WindowSet, require_window, split_sequences
from ckanio.models.layers.standardize import InputStandardization
from ckanio.models.registry import ModelInfo, create_model, model_info, sigma_variant
from ckanio.storage.ownership import check_output_dir
from ckanio.storage.run_folder import (
    CHECKPOINT,
    CHECKPOINT_LAST,
    CONFIG,
    load_checkpoint,
    read_config,
)
from ckanio.utils.dictdiff import dict_diff
from ckanio.utils.errors import CkanioError, RunError, UsageError

DEVICES = ("auto", "cpu", "cuda", "cuda:N")


@dataclass
class RunPlan:
    cfg: ExperimentConfig
    """The request with the model's window history filled in."""
    run_dir: Path
    resume: bool
    model: torch.nn.Module
    model_args: dict
    """Factory arguments as recorded (in_channels, out_dim, window filled in)."""
    info: ModelInfo
    sequences: list[ImuSequence]
    split: dict[str, list[str]]
    parts: dict[str, list[ImuSequence]]
    train_set: WindowSet
    val_set: WindowSet
    data_resolved: str = ""
    """The data spec with its path made absolute when the run was planned (config.json data.resolved), so that
    the run's walks are found from any directory later."""

    @property
    def n_parameters(self) -> int:
        return sum(p.numel() for p in self.model.parameters())


def check_train(t: TrainConfig, info: ModelInfo) -> None:
    """Every training setting in range and supported by the model (registry metadata)."""
    positive = {"epochs": t.epochs, "batch_size": t.batch_size, "patience": t.patience, "seq_window": t.seq_window,
                "seq_stride": t.seq_stride}
    for name, v in positive.items():
        if not isinstance(v, int) or v < 1:
            raise UsageError(f"--{name.replace('_', '-')} must be a positive integer, got {v!r}")
    for name in ("windows_per_epoch", "val_windows"):
        v = getattr(t, name)
        if v is not None and (not isinstance(v, int) or v < 1):
            raise UsageError(f"--{name.replace('_', '-')} must be a positive integer or None, got {v!r}")
    if not t.lr > 0:
        raise UsageError(f"--lr must be positive, got {t.lr!r}")
    if t.weight_decay < 0 or t.lr_patience < 0 or t.nll_warmup_epochs < 0:
        raise UsageError("--weight-decay, --lr-patience and --nll-warmup-epochs must not be negative")
    if not 0 < t.lr_factor < 1:
        raise UsageError(f"--lr-factor must lie in (0, 1), got {t.lr_factor!r}")
    if t.warmup_steps < 0 or t.grad_clip < 0 or t.health_every < 0:
        raise UsageError("--warmup-steps, --grad-clip and --health-every must not be negative")
    if t.schedule_epochs is not None and (not isinstance(t.schedule_epochs, int) or t.schedule_epochs < t.epochs):
        raise UsageError(f"--schedule-epochs must be at least --epochs ({t.epochs}), got {t.schedule_epochs!r}")
    if not 0 <= t.stop_levelled < 1 or t.stop_min_epochs < 4:
        raise UsageError(f"--stop-levelled must lie in [0, 1) and --stop-min-epochs be at least 4, got "
                         f"{t.stop_levelled!r} and {t.stop_min_epochs!r}")
    if t.xy_stats not in ("per-channel", "pooled"):
        raise UsageError(f"--xy-stats must be per-channel or pooled, got {t.xy_stats!r}")
    if t.lr_schedule not in ("plateau", "cosine"):
        raise UsageError(f"--lr-schedule must be plateau or cosine, got {t.lr_schedule!r}")
    if t.loss in VELOCITY_LOSSES and t.protocol == "sequence":
        raise UsageError(f"--loss {t.loss} is a window loss; protocol 'sequence' trains on cumulative positions")
    if t.loss == "displacement" and (not isinstance(t.displacement_windows, int) or t.displacement_windows < 1):
        raise UsageError(f"--displacement-windows must be a positive integer, got {t.displacement_windows!r}")
    if t.loss not in info.losses and t.loss not in VELOCITY_LOSSES:
        sigma = sigma_variant(info.name) if t.loss == "nll" else None
        hint = f"; {sigma} has a sigma output" if sigma else ""
        raise UsageError(f"model {info.name} cannot train with loss {t.loss!r} (it supports: "
                         f"{', '.join(info.losses)}{hint})")
    if t.protocol not in info.protocols:
        raise UsageError(f"model {info.name} cannot train with protocol {t.protocol!r} "
                         f"(it supports: {', '.join(info.protocols)})")
    check_device(t.device)
    from ckanio.utils.torch_compile import compiler_missing
    if t.compile == "on" and compiler_missing():
        raise UsageError(f"--compile on: {compiler_missing()} (use --compile off or auto)")


def check_device(name: str) -> None:
    if name in ("auto", "cpu"):
        return
    if name == "cuda" or (name.startswith("cuda:") and name[5:].isdigit()):
        if not torch.cuda.is_available():
            raise UsageError(f"--device {name}: CUDA is not available on this machine (use cpu or auto)")
        if ":" in name and int(name[5:]) >= torch.cuda.device_count():
            raise UsageError(f"--device {name}: this machine has {torch.cuda.device_count()} CUDA device(s)")
        return
    raise UsageError(f"--device {name!r} is not one of {', '.join(DEVICES)}")


def check_windows(w: WindowConfig) -> None:
    if not isinstance(w.window, int) or w.window < 2:
        raise UsageError(f"--window must be an integer of at least 2 samples, got {w.window!r}")
    if not isinstance(w.stride, int) or w.stride < 1:
        raise UsageError(f"--stride must be a positive integer, got {w.stride!r}")
    if w.target_dim not in (2, 3):
        raise UsageError(f"--target-dim must be 2 or 3, got {w.target_dim!r}")
    if w.amplitude_axes not in AXES:
        raise UsageError(f"--amplitude-axes must be one of {', '.join(AXES)}, got {w.amplitude_axes!r}")
    if w.amplitude_axes != "all" and w.amplitude_horizon_s is None:
        raise UsageError(f"--amplitude-axes {w.amplitude_axes} says which axes the walker's amplitude is read over: "
                         "it needs --amplitude-horizon-s")
    if w.amplitude_horizon_s is not None:
        h = w.amplitude_horizon_s
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not h > 0 or h == float("inf"):
            raise UsageError(f"--amplitude-horizon-s must be a positive number of seconds, got {h!r}")
        if w.rate_hz is None:
            raise UsageError("--amplitude-horizon-s needs one sample rate for all walks (its horizon is counted in "
                             "samples, as the stream counts it): set --rate-hz")


def build_model(cfg: ExperimentConfig) -> tuple[torch.nn.Module, dict]:
    """The model, built from the training seed (its initial weights are part of the run)."""
    args = {"in_channels": 6, "out_dim": cfg.windows.target_dim, "window": cfg.windows.window, **cfg.model_args}
    if "rate" in model_info(cfg.model).inputs:
        if cfg.windows.rate_hz is None:
            raise UsageError(f"model {cfg.model} needs one sample rate for all walks: set --rate-hz")
        args.setdefault("rate_hz", cfg.windows.rate_hz)
    if args.get("amplitude") == "bounce" and (cfg.windows.amplitude_horizon_s is None
                                              or cfg.windows.amplitude_axes != "vertical"):
        raise UsageError("--model-args amplitude bounce reads a window's bounce against the walker's: it needs "
                         "--amplitude-horizon-s T --amplitude-axes vertical (ckanio/models/amplitude.py)")
    torch.manual_seed(cfg.train.seed)
    try:
        model = create_model(cfg.model, **args)
    except CkanioError:
        raise
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        raise UsageError(f"model {cfg.model} does not accept --model-args {cfg.model_args}: "
                         f"{str(e).splitlines()[0] if str(e) else e.__class__.__name__}") from None
    for key, value in getattr(model, "recorded_args", dict)().items():  # working-form choices, always recorded
        args.setdefault(key, value)
    if cfg.train.protocol == "sequence":  # trained per frame: a window's velocity is its frames' mean
        args["readout"] = model.readout = "mean"
    if cfg.init_from:
        load_init_weights(cfg, model, args)
    return model, args


def load_init_weights(cfg: ExperimentConfig, model: torch.nn.Module, args: dict) -> dict:
    """``--init-from RUN``: the run's best weights into ``model`` (same registered model, same arguments, every
    tensor's shape). Returns the provenance config.json records; one-line errors, nothing written."""
    path = Path(cfg.init_from) / CHECKPOINT
    if not Path(cfg.init_from).is_dir():
        raise RunError(cfg.init_from, "--init-from: run folder does not exist")
    ckpt = load_checkpoint(path)
    if ckpt.get("model") != cfg.model:
        raise UsageError(f"--init-from {cfg.init_from}: its model is {ckpt.get('model')!r}, this run trains "
                         f"{cfg.model!r} (fine-tuning keeps the model)")
    theirs = ckpt.get("model_args", {})
    differ = sorted(k for k in set(theirs) | set(args) if k != "readout" and theirs.get(k) != args.get(k))
    if differ:
        raise UsageError(f"--init-from {cfg.init_from}: other model arguments ("
                         + "; ".join(f"{k}: {theirs.get(k)!r} there, {args.get(k)!r} here" for k in differ[:4])
                         + "); repeat the run's own --model-args and --window")
    try:
        model.load_state_dict(ckpt["state_dict"])
    except (KeyError, RuntimeError) as e:
        raise RunError(path, f"--init-from: the weights do not fit the model ({str(e).splitlines()[0][:160]})") from None
    return init_provenance(cfg.init_from, ckpt)


def init_provenance(init_from: str, ckpt: dict | None = None) -> dict:
    """Where a fine-tuned run's first weights came from: config.json's ``init_from`` block."""
    ckpt = ckpt if ckpt is not None else load_checkpoint(Path(init_from) / CHECKPOINT)
    return {"run": init_from, "resolved": str(Path(init_from).resolve()), "epoch": ckpt.get("epoch"),
            "val_loss": ckpt.get("val_loss")}



def check_output(run_dir: Path, cfg: ExperimentConfig, resume: bool) -> dict | None:
    """A new run needs a new, empty or ours-and-unused folder; a resumed one the same settings.
    Returns the resumed run's (migrated) config.json, None for a new run."""
    has_run = (run_dir / CONFIG).is_file() or (run_dir / CHECKPOINT_LAST).is_file()
    if not resume:
        if has_run:
            raise RunError(run_dir, "already holds a run; pass --resume to continue it or choose another --out")
        check_output_dir(run_dir, "run")
        return None
    if not (run_dir / CONFIG).is_file():
        raise RunError(run_dir, "has no run to resume (no config.json); drop --resume to start one")
    recorded = read_config(run_dir)
    have = ExperimentConfig.from_dict(recorded, str(run_dir / CONFIG)).request_dict()
    have["model"]["args"] = {k: v for k, v in recorded["model"].get("args", {}).items()}
    want = cfg.request_dict()
    want["model"]["args"] = {**have["model"]["args"], **cfg.model_args}  # filled-in args are the run's own
    for key in ("device", "compile"):  # a run may move to another device, or resume compiled or eager
        have["train"].pop(key, None), want["train"].pop(key, None)
    diff = dict_diff(have, want, "in the run", "requested")
    if diff:
        raise RunError(run_dir / CONFIG, "--resume with other settings than the run's (" + "; ".join(diff[:4])
                       + (f"; and {len(diff) - 4} more" if len(diff) > 4 else "") + "); repeat the run's own settings")
    return recorded


def check_request(cfg: ExperimentConfig, run_dir: Path, resume: bool = False):
    """Every check that needs no data: settings, model, device, output folder. Writes nothing.
    Returns the request with the model's window history filled in, the model, its args, its info and,
    on resume, the run's recorded config."""
    info = model_info(cfg.model)
    if info.built_from_runs:
        raise UsageError(f"model {cfg.model} is built from trained runs, not trained: "
                         "workbench ensemble RUN RUN ... --out DIR")
    check_windows(cfg.windows)
    check_train(cfg.train, info)
    model, args = build_model(cfg)
    if cfg.train.protocol == "sequence" and not hasattr(model, "forward_frames"):  # e.g. a wrapper without frames
        raise UsageError(f"model {cfg.model} with --model-args {cfg.model_args} gives one velocity per window; "
                         "protocol 'sequence' needs one per frame")
    cfg = replace(cfg, windows=replace(cfg.windows, history=getattr(model, "context_windows", 1),
                                       forward_axis="forward_axis" in model_info(cfg.model).inputs,
                                       device_heading=bool(getattr(model, "reads_device_heading", False))))
    recorded = check_output(Path(run_dir), cfg, resume)
    DataSpec.parse(cfg.data)
    return cfg, model, args, info, recorded


def resolve(cfg: ExperimentConfig, run_dir: Path, resume: bool = False,
            progress=None) -> RunPlan:
    """Check everything and build what training needs; writes nothing."""
    run_dir = Path(run_dir)
    cfg, model, args, info, recorded = check_request(cfg, run_dir, resume)
    spec = DataSpec.parse(cfg.data)
    sequences = load_dataset(spec, progress=progress, rate_hz=cfg.windows.rate_hz)
    if len(sequences) < 3:
        raise UsageError(f"{spec.path}: {len(sequences)} sequence(s); the 8:1:1 train/val/test split needs at least 3")
    for seq in sequences:
        require_window(seq, cfg.windows.window)
    try:
        split = split_sequences([s.name for s in sequences], cfg.split_seed, test=fixed_test_split(spec.path))
    except ValueError as e:
        raise UsageError(f"{spec.path}: {e}") from None
    if recorded is not None:
        if recorded["data"].get("split") not in (None, split):
            raise RunError(run_dir / CONFIG, f"the dataset {cfg.data} no longer gives the run's split "
                                             "(sequences were added or removed); nothing was written")
    by_name = {s.name: s for s in sequences}
    parts = {k: [by_name[n] for n in names] for k, names in split.items()}
    train_windows = cfg.windows
    if cfg.train.protocol == "sequence":  # RoNIN's LSTM/TCN protocol; validation keeps the uniform windows
        train_windows = replace(cfg.windows, window=cfg.train.seq_window, stride=cfg.train.seq_stride,
                                frame_targets=True)
        for seq in parts["train"]:
            require_window(seq, train_windows.window)
    if cfg.train.loss == "displacement" and cfg.windows.window % cfg.windows.stride:
        raise UsageError(f"--loss displacement lays windows end to end: --window {cfg.windows.window} must be a "
                         f"multiple of --stride {cfg.windows.stride}")
    train_set, val_set = WindowSet(parts["train"], train_windows), WindowSet(parts["val"], cfg.windows)
    if len(train_set) == 0 or len(val_set) == 0:
        raise UsageError(f"{spec.path}: no training or validation windows at window {cfg.windows.window}, "
                         f"stride {cfg.windows.stride}")
    if not cfg.init_from:  # fine-tuned weights keep their own standardisation
        norm = getattr(model, "input_norm", None)
        # a model in the canonical frame standardises canonical-frame input: pooled x/y statistics, which the
        # frame does not change (ckanio/models/canonical.py)
        xy_stats = "pooled" if getattr(model, "canonical", False) else cfg.train.xy_stats
        mean, std = train_set.channel_stats(xy_stats)
        drop = getattr(model, "heading_channels", 0)  # the device frame reads the heading, the inner model not
        mean, std = (mean[:-drop], std[:-drop]) if drop else (mean, std)
        if isinstance(norm, InputStandardization):  # the baselines: standardised or raw, as the protocol says
            if cfg.train.input_treatment == "standardised":
                norm.set(mean, std)
        elif hasattr(model, "set_input_stats"):  # CKANIO standardises under both (the paper's own input treatment)
            model.set_input_stats(mean, std)
    if hasattr(model, "calibrate") and not cfg.init_from:  # a closed-form fit on the training split (pdr)
        model.calibrate(train_set)
    return RunPlan(cfg, run_dir, resume, model, args, info, sequences, split, parts, train_set, val_set,
                   resolved_spec(spec))

