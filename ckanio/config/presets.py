"""Named training presets: each a set of overrides of ``TrainConfig``'s defaults (which are the
paper's protocol). ``workbench train|demo|reproduce --preset NAME`` starts from one; every field
can still be set on its own. The defaults live only in the dataclasses; a preset names a delta.
"""

from __future__ import annotations

from dataclasses import replace

from ckanio.config.train import TrainConfig
from ckanio.utils.errors import UsageError

PRESETS: dict[str, dict] = {
    # the paper's uniform protocol: Adam lr 1e-4, batch 512, up to 100 epochs of every window
    "paper": {},
    # the synthetic Table 1 matrix in about 40 min on 2 CPU cores (the paper's lr 1e-4 barely moves in 70 steps)
    "reduced": {"epochs": 6, "windows_per_epoch": 1500, "batch_size": 128, "lr": 1e-3, "val_windows": 600,
                "patience": 6},
    # 12 epochs x 7,500 windows, cosine decay to lr/100, no early stop: cut from the curves benchmarks/learning_curves.py
    # measured (docs/results.md, "How long to train"); the studies start from it and state their own budget on top
    # (benchmarks/study_converged.py: to the learning-curve rule, capped)
    "standard": {"epochs": 12, "windows_per_epoch": 7_500, "batch_size": 128, "lr": 1e-3, "val_windows": 2_000,
                 "patience": 12, "lr_schedule": "cosine"},
    # `workbench demo`: 6 x 10,000 windows at batch 128 with cosine decay (468 steps), sized for 5 min on 2 cores on a
    # slow day now that CKANIO starts as its shortcuts (residual_init "zero"; docs/results.md, "CKANIO that learns").
    # 4 epochs until 2026-12-17 (generator v2's world: 0.35x standing still's ATE); on generator v4's world, which
    # loops like the real walks, 4 epochs reached 0.49x and 6 reach 0.37x (docs/real-walks.md). The former 6 x 20,000
    # at batch 512 took 509 s at a 125 GFLOP/s peak (2026-12-16)
    # Since 2026-12-24 the demo trains its method (ckanio/config/demo.py: 2-s windows) under it: 158 s at a 121 GFLOP/s
    # peak, 0.35x standing still's synthetic ATE (docs/the-demo-on-real-walks.md)
    "demo": {"epochs": 6, "lr": 1e-3, "windows_per_epoch": 10_000, "batch_size": 128, "lr_schedule": "cosine"},
}
PRESET_NAMES = tuple(PRESETS)


def train_preset(name: str, base: TrainConfig | None = None) -> TrainConfig:
    if name not in PRESETS:
        raise UsageError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    return replace(base or TrainConfig(), **PRESETS[name])
