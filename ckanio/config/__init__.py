"""What a run is asked to do, declared once: ``ExperimentConfig`` (experiment.py: data, model,
split, and config.json's format and migration), ``TrainConfig`` (train.py), the named training
presets (presets.py); ``WindowConfig`` lives with the windows (ckanio/data/windows.py). Plain
dataclasses: no trainer, no I/O. Imports ckanio.data and ckanio.utils only."""

from ckanio.config.experiment import ExperimentConfig
from ckanio.config.train import TrainConfig
from ckanio.data.windows import WindowConfig

__all__ = ["ExperimentConfig", "TrainConfig", "WindowConfig"]
