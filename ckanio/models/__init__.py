"""Networks: ChebyKAN layers, EKSA, CKANIO and the baselines, behind one registry."""

from ckanio.models.registry import create_model, list_models, register_model

__all__ = ["create_model", "list_models", "register_model"]
