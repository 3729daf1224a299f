"""Model registry: ``@register_model("name")`` on a factory, ``create_model(name, **args)``.

Factories take only plain JSON-able keyword arguments, so a run's config.json and checkpoint
can rebuild any model from ``(name, args)`` alone.
"""

from __future__ import annotations

from typing import Callable

import torch.nn as nn

_REGISTRY: dict[str, Callable[..., nn.Module]] = {}


def register_model(name: str) -> Callable[[Callable[..., nn.Module]], Callable[..., nn.Module]]:
    def deco(factory: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        if name in _REGISTRY:
            raise ValueError(f"model '{name}' is already registered")
        _REGISTRY[name] = factory
        return factory
    return deco


def create_model(name: str, **kwargs) -> nn.Module:
    _load_builtin()
    if name not in _REGISTRY:
        raise KeyError(f"unknown model '{name}'; registered: {', '.join(list_models())}")
    return _REGISTRY[name](**kwargs)


def list_models() -> list[str]:
    _load_builtin()
    return sorted(_REGISTRY)


def _load_builtin() -> None:
    """Import the modules that register the built-in models (idempotent)."""
    import ckanio.models.ckanio  # noqa: F401
    import ckanio.models.imunet  # noqa: F401
    import ckanio.models.rnin  # noqa: F401
    import ckanio.models.ronin_lstm  # noqa: F401
    import ckanio.models.ronin_resnet  # noqa: F401
    import ckanio.models.ronin_tcn  # noqa: F401
    import ckanio.models.tlio  # noqa: F401
