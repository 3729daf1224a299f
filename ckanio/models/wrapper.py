"""What every model wrapper (ckanio/models/amplitude.py, polar.py) shares: the inner model as the module ``inner``
(its parameters' names gain the prefix ``inner.``), and every attribute the wrapper does not have looked up on it,
through ``delegate`` (a subclass may transform or refuse some names there)."""

from __future__ import annotations

import torch.nn as nn


class InnerModelWrapper(nn.Module):
    def __init__(self, inner: nn.Module) -> None:
        super().__init__()
        self.inner = inner

    def __getattr__(self, name: str):
        if name.startswith("__") or "_modules" not in self.__dict__:  # copy/pickle probing a half-built object
            raise AttributeError(name)
        try:
            return super().__getattr__(name)
        except AttributeError:
            pass
        return self.delegate(self._modules["inner"], name)

    def delegate(self, inner: nn.Module, name: str):
        """The attribute ``name`` the wrapper has not, from the inner model."""
        return getattr(inner, name)

    def inner_recorded_args(self) -> dict:
        """The inner model's working-form arguments (ckanio/engine/plan.py records them), {} where it has none."""
        return getattr(self._modules["inner"], "recorded_args", dict)()
