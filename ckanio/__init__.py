"""CKANIO core: learned inertial odometry with Chebyshev-KAN networks.

Data flows one way through the rooms, each a subpackage that imports only the ones above it here:

    utils    errors, geometry, progress, array helpers          (imports nothing of ckanio)
    data     ImuSequence, dataset readers, synthetic walks, windows
    models   registry, layers/, one file per network
    config   ExperimentConfig, TrainConfig, presets
    storage  the run folder, ownership markers, atomic writes
    eval     predict, integrate, metrics, evaluate
    explain  drift, motion context, attribution, attention stats, kan/
    deploy   backends, ONNX, streaming, infer, export
    engine   plan (resolve) -> execute, trainer, distributed
    study    matrix, launchers, statistics, comparison

Never imports workbench, rerun, viser or plotly (tests/test_imports.py checks it). ``import ckanio``
is light: the names below are loaded on first use.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "CkanioError": "ckanio.utils.errors", "DataError": "ckanio.utils.errors", "RunError": "ckanio.utils.errors",
    "DataSpec": "ckanio.data.dataset", "load_dataset": "ckanio.data.dataset",
    "ImuSequence": "ckanio.data.sequence",
    "WindowConfig": "ckanio.data.windows", "WindowSet": "ckanio.data.windows", "split_sequences": "ckanio.data.windows",
    "SyntheticSpec": "ckanio.data.synthetic.generate", "write_dataset": "ckanio.data.synthetic.generate",
    "ExperimentConfig": "ckanio.config.experiment", "TrainConfig": "ckanio.config.train",
    "create_model": "ckanio.models", "list_models": "ckanio.models", "register_model": "ckanio.models",
    "evaluate_run": "ckanio.engine.execute", "run_experiment": "ckanio.engine.execute",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ckanio' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
