"""``workbench demo``'s method: what the demo trains, declared once (its budget is the "demo" preset, presets.py).

Since 2026-12-24 the demo trains the configuration with the best figures on the real phone walks
(benchmarks/sim_to_real_v6_windows.json, docs/three-steps-a-window.md): CKANIO reading its windows with the step
amplitude taken out (``amplitude normalized``, ckanio/models/amplitude.py), its velocity put out as a speed and a
direction (``head polar``, ckanio/models/polar.py), trained on the speed and the heading apart (``--loss
speed-heading``), on 2-s windows (400 samples at 200 Hz), in generator v6's world (walkers who slow in turns and keep
stepping); on the real walks it walks the speeds along the phone's own heading at one hold per walk
(``--heading-fusion walk``, ckanio/eval/heading_fusion.py), the model read at 2 turns about gravity (since
2026-12-25, ``DEMO_ROTATIONS``). Measured at the demo's budget (6 epochs, seed 0,
2026-12-24): synthetic test ATE 0.35x standing still's (the former demo, plain CKANIO with MSE on v4: 0.37x); the four
OxIOD walks walked at 0.87-0.93 of their distance, every one below standing still's ATE (the former: 0.53 on the
first walk, ATE above standing still's). ``workbench demo --model-args ... --loss ... --window ...
--synthetic.version ...`` overrides any part of it; ``workbench train`` keeps the plain defaults (the paper's model,
MSE, 1-s windows, generator v4).
"""

from __future__ import annotations

from dataclasses import replace

from ckanio.config.experiment import ExperimentConfig
from ckanio.config.train import TrainConfig
from ckanio.data.windows import WindowConfig

DEMO_MODEL_ARGS = {"amplitude": "normalized", "head": "polar"}
"""The wrappers around the demo's model: the step amplitude taken out of its windows, a polar (speed, direction) head.
``workbench demo --model-args`` adds to them, a given key winning (``amplitude raw head vector``: the model as
published). Not the dataclass default: tyro would turn a non-empty dict default into fixed per-key options."""
DEMO_LOSS = "speed-heading"
"""The demo's training loss (TrainConfig.loss)."""
DEMO_WINDOW = 400
"""The demo's window in samples (2 s at 200 Hz)."""
DEMO_SYNTHETIC_VERSION = 6
"""The generator version of the walks the demo writes and trains on."""
DEMO_HOLD = "walk"
"""The heading fusion of the demo's real-walk lines: one hold per walk (offline: the whole walk is read first)."""
DEMO_ROTATIONS = 2
"""The turns about gravity the demo reads its trained model at on the real walks (``workbench demo --real-rotations``,
what ``workbench ensemble RUN --rotations K`` writes as a folder; its synthetic test walks are read once): the rule on
the synthetic test walks (the smallest K within 1 % of the best mean ATE) over K in 2, 4, 8, benchmarks/rotations_k248.json's
``chosen_rotations`` (docs/turns-and-mirrors.md). Over the demo's method's 9 seeds on the real walks 2 turns beat one
reading (0.79 [0.70, 0.89]) and tie 4 (1.01 [0.98, 1.04]) at half the passes."""


def demo_experiment(train: TrainConfig | None = None) -> ExperimentConfig:
    """The demo's ExperimentConfig as its command line starts from (before the preset's budget): the plain defaults
    with the demo's loss and window; its model arguments are added by ``with_demo_model_args``."""
    return ExperimentConfig(windows=WindowConfig(window=DEMO_WINDOW), train=replace(train or TrainConfig(), loss=DEMO_LOSS))


def with_demo_model_args(cfg: ExperimentConfig) -> ExperimentConfig:
    """``cfg`` with the demo's model arguments under the ones it names (those win)."""
    return replace(cfg, model_args={**DEMO_MODEL_ARGS, **cfg.model_args})
