"""The networks: CKANIO (ckanio.py), the paper's baselines and classical PDR (pdr.py), one file each, every one registering
itself with its metadata in registry.py (which imports no model); shared blocks in layers/.
Importing this package registers every built-in model."""

from ckanio.models import (  # noqa: F401  (registration)
    ckanio,
    ensemble,
    imunet,
    pdr,
    rnin,
    ronin_lstm,
    ronin_resnet,
    ronin_tcn,
    tlio,
)
from ckanio.models.registry import (
    ModelInfo,
    create_model,
    display_name,
    list_models,
    model_info,
    register_model,
)

__all__ = ["ModelInfo", "create_model", "display_name", "list_models", "model_info", "register_model"]
