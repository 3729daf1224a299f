"""CKANIO core: IMU sequences, dataset readers, synthetic pedestrians, windows, the CKANIO model
and baselines, training, trajectory integration, metrics and run folders.

Never imports workbench, rerun, viser or plotly (tests/test_imports.py checks it).
"""

__version__ = "0.1.0"

from ckanio.data.dataset import DataSpec, load_dataset
from ckanio.data.sequence import ImuSequence
from ckanio.data.windows import WindowConfig, WindowSet, split_sequences
from ckanio.errors import CkanioError, DataError, RunError
from ckanio.config import ExperimentConfig
from ckanio.data.synthetic.generate import SyntheticSpec, write_dataset
from ckanio.experiment import evaluate_run, run_experiment
from ckanio.models.registry import create_model, list_models, register_model
from ckanio.train import TrainConfig

__all__ = [
    "CkanioError", "DataError", "DataSpec", "ExperimentConfig", "ImuSequence", "RunError", "SyntheticSpec",
    "TrainConfig", "WindowConfig", "WindowSet", "create_model", "evaluate_run", "list_models", "load_dataset",
    "register_model", "run_experiment", "split_sequences", "write_dataset",
]
