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
    # the evidence study (benchmark v2, 3 seeds): 12 epochs x 7,500 windows, cosine decay to lr/100, no early stop;
    # sized so CKANIO, its EKSA variants and RoNIN ResNet on 2 columns x 3 seeds run in about 1.5 h on 2 cores
    # (README, "The evidence study"); benchmarks/learning_curves.py measured the curves it is cut from
    "standard": {"epochs": 12, "windows_per_epoch": 7_500, "batch_size": 128, "lr": 1e-3, "val_windows": 2_000,
                 "patience": 12, "lr_schedule": "cosine"},
    # `workbench demo`: about 4 min on 2 CPU cores on a fast day, 509 s on a slow one (fp32 matmul peak 125 GFLOP/s,
    # 2026-12-16). 6 x 10,000 windows took 256 s there but left the demo's ATE at 0.58 of standing still's, above the
    # 0.5 its test asks of a visible result (README, Performance)
    "demo": {"epochs": 6, "lr": 1e-3, "windows_per_epoch": 20_000},
}
PRESET_NAMES = tuple(PRESETS)


def train_preset(name: str, base: TrainConfig | None = None) -> TrainConfig:
    if name not in PRESETS:
        raise UsageError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    return replace(base or TrainConfig(), **PRESETS[name])
