"""The experiment request, and config.json: its format version, its migration, its reading.

``ExperimentConfig`` is what one run is asked to do; every setting is declared once, here and in
the dataclasses it nests (``WindowConfig``, ``TrainConfig``), with its default and its docstring
(the CLI's ``--help`` is generated from them). ``config.json`` records the resolved request plus
what the run found (split, parameters, versions):

    format_version  int; FORMAT_VERSION for runs made now (absent = format 1)
    model           {name, args, n_parameters}
    data            {spec, split_seed, split {train, val, test}, train_mean_speed_m_s}
    windows         WindowConfig fields;   train   TrainConfig fields;   seed   training seed
    versions, created, processes

Migration (``migrate``): format 1 (runs before 2026-12-14) had no ``format_version`` and kept a
``data.synthetic`` block (what to generate when the data was absent: generation is now an explicit
step, so the block is dropped). Format 2 (before 2026-12-16) had no ``windows.rate_hz``: those runs windowed
each dataset at its native rate, so the migration sets it to None. Format 3 (before 2026-12-17) had no
``train.input_treatment``: its baselines read raw input, so the migration sets "as-published". Format 4 (before
2026-12-17, second session) had none of the working forms of "CKANIO that learns": the migration sets what those
runs did (no warmup, no clipping, per-channel x/y statistics, no health record, and for CKANIO models
residual_init "standard" and no base branch), so a resumed or compared old run keeps its own protocol. Reading any format: keys this version does not know are warned
about and ignored; keys that are missing take the dataclass defaults documented on each field.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from ckanio.config.train import TrainConfig
from ckanio.data.windows import WindowConfig
from ckanio.utils.errors import RunError, warn

FORMAT_VERSION = 5
"""config.json format written now; see ``migrate`` for the older ones."""
FORMAT_4_TRAIN = {"warmup_steps": 0, "grad_clip": 0.0, "xy_stats": "per-channel", "schedule_epochs": None,
                  "health_every": 0}
"""What every run of format <= 4 trained with, in the fields format 5 added."""
FORMAT_4_CKANIO_ARGS = {"residual_init": "standard", "base_branch": False}
"""What every CKANIO-family run of format <= 4 was built with."""


@dataclass
class ExperimentConfig:
    data: str = "synthetic:sessions/_data/synthetic-30x120s-seed0-v4"
    """Dataset spec KIND:PATH (kinds: ronin, ridi, imunet, tlio, rnin, euroc, foot, oxiod, oxiod-mag, oxiod-rig, ckanio, synthetic; a bare PATH is
    auto-detected). The default is the folder `workbench demo` generates."""
    model: str = "ckanio"
    """Registered model name (`workbench reproduce --help` lists them)."""
    model_args: dict = field(default_factory=dict)
    """Extra model factory arguments, KEY VALUE pairs with JSON values (e.g. channels '[8,16,16]');
    in_channels, out_dim and window are filled in from the data."""
    windows: WindowConfig = field(default_factory=WindowConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    split_seed: int = 0
    """Seed of the 8:1:1 train/val/test split by sequence; kept apart from the training seed so that runs of
    several training seeds are scored on the same test walks."""
    init_from: str | None = None
    """Fine-tune: start from the best weights (and the input standardisation) of this trained run, same model and
    model arguments; config.json records the run, its epoch and validation loss. None: fresh weights from the seed."""

    @staticmethod
    def from_dict(d: dict, where: str = "config.json") -> "ExperimentConfig":
        """From a (migrated) config.json dict; missing keys take defaults, unknown keys warn."""
        data = d.get("data", {})
        return ExperimentConfig(data=data.get("spec", ExperimentConfig.data), model=d["model"]["name"],
                                model_args=dict(d["model"].get("args", {})),
                                windows=build(WindowConfig, d.get("windows", {}), f"{where}: windows"),
                                train=build(TrainConfig, d.get("train", {}), f"{where}: train"),
                                split_seed=data.get("split_seed", 0), init_from=(d.get("init_from") or {}).get("run"))

    def request_dict(self) -> dict:
        """The settings a resumed run must match, in config.json's shape."""
        return {"data": {"spec": self.data, "split_seed": self.split_seed},
                "model": {"name": self.model, "args": self.model_args},
                "windows": dataclasses.asdict(self.windows), "train": dataclasses.asdict(self.train),
                "init_from": self.init_from}


def build(cls: type, d: dict, where: str) -> Any:
    """``cls(**d)`` that warns about (and drops) unknown keys; missing keys take the field defaults."""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - names)
    if unknown:
        warn(where, f"ignoring unknown setting(s) {', '.join(unknown)} (written by another ckanio version)")
    return cls(**{k: v for k, v in d.items() if k in names})


def migrate(d: dict, path: str = "config.json") -> dict:
    """Bring a config.json dict of any known format to FORMAT_VERSION (a new dict)."""
    if not isinstance(d, dict) or "model" not in d or "name" not in d.get("model", {}):
        raise RunError(path, "is not a ckanio run config (no model name)")
    d = {**d, "data": dict(d.get("data", {}))}
    version = d.get("format_version", 1)
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise RunError(path, f"has format_version {version!r}; this ckanio reads formats 1..{FORMAT_VERSION} "
                             "(upgrade ckanio to open it)")
    if version == 1:  # -> 2: synthetic generation left the experiment
        d["data"].pop("synthetic", None)
        version = 2
    if version == 2:  # -> 3: windows.rate_hz (one rate rule); older runs used each dataset's native rate
        d["windows"] = {"rate_hz": None, **d.get("windows", {})}
        version = 3
    if version == 3:  # -> 4: train.input_treatment; older baselines read raw input (CKANIO standardised itself)
        d["train"] = {"input_treatment": "as-published", **d.get("train", {})}
        version = 4
    if version == 4:  # -> 5: the working forms (docs/results.md, "CKANIO that learns"); older runs had none of them
        d["train"] = {**FORMAT_4_TRAIN, **d.get("train", {})}
        if str(d["model"]["name"]).startswith("ckanio"):
            d["model"] = {**d["model"], "args": {**FORMAT_4_CKANIO_ARGS, **d["model"].get("args", {})}}
        version = 5
    d["format_version"] = version
    return d
