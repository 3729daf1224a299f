"""``TrainConfig``: how one model is trained (the paper's protocol by default). Declared once here;
the trainer (ckanio/engine/trainer.py) reads it, the CLI generates its options from it and
ckanio/config/presets.py names deltas of it."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Literal


LOSSES = ("mse", "nll", "speed-heading", "displacement")
"""Every training loss (``TrainConfig.loss``)."""
VELOCITY_LOSSES = ("speed-heading", "displacement")
"""Losses any model with a velocity output can train with (the registry's ``losses`` name the others)."""


@dataclass
class TrainConfig:
    epochs: int = 100
    """Upper bound on epochs (the paper: 100)."""
    batch_size: int = 512
    """Windows per optimiser step (under torchrun: the global batch)."""
    lr: float = 1e-4
    """Adam learning rate (the paper: 1e-4)."""
    weight_decay: float = 0.0
    """Adam weight decay."""
    patience: int = 10
    """Stop after this many epochs without a better validation loss."""
    stop_levelled: float = 0.0
    """Stop once the run has levelled off: its best validation loss improved by less than this fraction over the
    run's last quarter of epochs (ckanio/engine/learning_curve.py, e.g. 0.05), checked from ``stop_min_epochs`` on;
    ``epochs`` is then the cap (0: off; ``patience`` applies either way)."""
    stop_min_epochs: int = 8
    """With ``stop_levelled``: the fewest epochs before the rule may stop a run (at 8 the last quarter is 2 epochs)."""
    lr_patience: int = 3
    """ReduceLROnPlateau: halve the LR after this many epochs without improvement."""
    lr_factor: float = 0.5
    """ReduceLROnPlateau: multiply the LR by this factor."""
    lr_schedule: Literal["plateau", "cosine"] = "plateau"
    """"plateau": halve on a validation plateau (lr_patience, lr_factor); "cosine": decay every optimiser step from lr
    to lr/100 over all epochs (a fixed budget that ends at a low LR, so the last epochs settle)."""
    schedule_epochs: int | None = None
    """With lr_schedule "cosine": the epochs the decay spans (None: ``epochs``). A run of fewer epochs than this is a
    true prefix of the longer run (the tuning runs of a matrix, ckanio/study/tuning.py)."""
    warmup_steps: int = 0
    """Linear LR warmup over this many optimiser steps, from lr/warmup_steps up to the schedule's LR (0: none)."""
    grad_clip: float = 0.0
    """Clip the global gradient norm to this value before each step (0: no clipping)."""
    augment_yaw: bool = True
    """Random rotation about world z of each training window (RoNIN's augmentation)."""
    windows_per_epoch: int | None = None
    """Train on a random subset of this many windows per epoch (None: all)."""
    val_windows: int | None = None
    """Validate on this many evenly spaced validation windows (None: all), the same every epoch."""
    protocol: Literal["window", "sequence"] = "window"
    """"window": the uniform protocol (every method, window -> mean velocity). "sequence": RoNIN's
    sequence-to-sequence training of its LSTM and TCN: ``seq_window``-frame windows every
    ``seq_stride`` frames, a velocity per frame, loss = MSE of the cumulative sums of the per-frame
    velocities (RoNIN's GlobalPosLoss, mode "full", in frame x m/s units as the original)."""
    seq_window: int = 400
    """With protocol "sequence": frames per training window (RoNIN: 400)."""
    seq_stride: int = 100
    """With protocol "sequence": frames between training windows (RoNIN: 100)."""
    loss: Literal["mse", "nll", "speed-heading", "displacement"] = "mse"
    """"mse" (the uniform protocol), "nll" (TLIO's Gaussian NLL; models with ``forward_with_sigma``) or
    "speed-heading" (any model: speed and heading errors apart, so an uncertain heading does not shorten the speed;
    ckanio/engine/trainer.py ``speed_heading_loss``) or "displacement" (any model: the error of the displacement
    integrated over ``displacement_windows`` windows laid end to end, as RoNIN's and TLIO's losses integrate over
    seconds; ``displacement_loss``). Validation is MSE under every loss."""
    displacement_windows: int = 5
    """With loss "displacement": windows per integrated stretch (5 one-second windows: 5 s)."""
    nll_warmup_epochs: int = 0
    """With loss="nll": train this many epochs on MSE first."""
    input_treatment: Literal["standardised", "as-published"] = "standardised"
    """"standardised" (the uniform protocol): every network's input is standardised per channel with the training
    split's mean and std, stored in the model (checkpoint, ONNX graph); "as-published": as each original, i.e.
    CKANIO standardises (the paper) and the baselines read raw world-frame gyro and acc (gravity on z). PDR is
    closed-form physics on raw input under both. With per-channel standardisation a constant g on acc z is removed
    by the mean, so a "w/o gravity" column only shows a difference "as-published" (docs/results.md, "Fed alike, tuned alike")."""
    xy_stats: Literal["per-channel", "pooled"] = "per-channel"
    """Standardisation statistics of each world vector's x and y: "per-channel" (each its own mean and std) or
    "pooled" (mean 0 and one std from x^2 + y^2), the only form that commutes with the yaw augmentation."""
    health_every: int = 25
    """Record training health (ckanio/explain/health.py: per-layer gradient norm, update/weight ratio, activation
    statistics, tanh saturation, Chebyshev order energy) every this many optimiser steps into RUN/health.h5 (0: off)."""
    seed: int = 0
    """Training seed: initial weights, window order, augmentation (the split has its own seed)."""
    device: str = "auto"
    """"auto" (CUDA when present), "cpu" or "cuda"."""
    compile: Literal["auto", "on", "off"] = "auto"
    """torch.compile (inductor) of the training step: "auto" compiles runs of at least 1000 optimiser steps when a
    C/C++ compiler is present (shorter runs do not repay the compile time; ckanio/utils/torch_compile.py), "on", "off"."""
    epoch_snapshots: bool = True
    """Keep every epoch's ChebyKAN activation curves, edge importance and EKSA maps of fixed validation windows in
    RUN/epochs.h5 (ckanio/explain/kan/snapshots.py; models without ChebyKAN layers write none)."""
    precision: Literal["fp32", "bf16"] = "fp32"
    """"bf16": bfloat16 autocast in training and evaluation (for CUDA; slower on CPUs without bf16 units)."""

    def to_dict(self) -> dict:
        return asdict(self)
