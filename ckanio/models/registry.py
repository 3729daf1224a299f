"""Model registry: each model is one file that registers its factory *with its metadata*.

    @register_model("tlio", display="TLIO", outputs=("velocity", "sigma"), losses=("mse", "nll"),
                    cost_rank=70, original_protocol={"loss": "nll"}, table_order=60)
    def tlio(**kwargs) -> nn.Module: ...

``create_model(name, **args)`` builds one; ``model_info(name)`` returns its :class:`ModelInfo`,
which the plan checks (loss and protocol against what the model can do), the matrix (default
methods, cost order, original protocols), the tables (display names, blocks) and the viewer read,
so adding a model is one file. Factories take only plain JSON-able keyword arguments, so a run's
config.json and checkpoint rebuild any model from ``(name, args)`` alone.

This module imports no model: each model file imports it and registers itself, and
``ckanio.models`` (its ``__init__``) imports every built-in model file, as timm does; importing any
``ckanio.models.*`` module runs that ``__init__`` first, so the registry is always complete.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import torch.nn as nn

from ckanio.utils.errors import UsageError

GROUPS = ("comparison", "ablation", "extra")
OUTPUTS = ("velocity", "sigma", "frames")


@dataclass(frozen=True)
class ModelInfo:
    name: str
    factory: Callable[..., nn.Module]
    display: str
    """Name in tables, legends and the viewer ("RoNIN ResNet")."""
    group: str = "extra"
    """"comparison" (Table 1's comparison block), "ablation" (its ablation block) or "extra"
    (registered, trainable, not in the default matrix)."""
    outputs: tuple[str, ...] = ("velocity",)
    """What the network can emit: "velocity" (B, D) always; "sigma": a log-sigma head
    (``forward_with_sigma``); "frames": a velocity per frame (``forward_frames``)."""
    losses: tuple[str, ...] = ("mse",)
    """Training losses it supports: "mse"; "nll" (Gaussian NLL, needs "sigma")."""
    protocols: tuple[str, ...] = ("window",)
    """"window" (the uniform protocol); "sequence" (RoNIN's per-frame training, needs "frames")."""
    cost_rank: int = 50
    """Relative training cost on a CPU (benchmarks/throughput.py); the matrix runs the highest first."""
    original_protocol: dict = field(default_factory=dict)
    """TrainConfig overrides for how the original trained (``reproduce --original-protocols``)."""
    table_order: int = 1000
    """Row order in Table 1 (then by name)."""
    inputs: tuple[str, ...] = ("imu",)
    """What the model reads: "imu" (world-frame gyro and acc, 6 channels); "forward_axis" adds the device's y
    axis in the world frame (3 more channels, ``WindowConfig.forward_axis``); "rate": the factory takes the
    run's sample rate as ``rate_hz``."""
    built_from_runs: bool = False
    """Built from trained runs, never trained itself (the seed ensemble, ckanio/models/ensemble.py): ``list_models()``
    leaves it out, so training, the matrix and the per-model tests see only trainable models."""


_REGISTRY: dict[str, ModelInfo] = {}


def register_model(name: str, *, display: str | None = None, group: str = "extra",
                   outputs: tuple[str, ...] = ("velocity",), losses: tuple[str, ...] = ("mse",),
                   protocols: tuple[str, ...] = ("window",), cost_rank: int = 50,
                   original_protocol: dict | None = None, table_order: int = 1000,
                   inputs: tuple[str, ...] = ("imu",),
                   built_from_runs: bool = False) -> Callable[[Callable[..., nn.Module]], Callable[..., nn.Module]]:
    if group not in GROUPS:
        raise ValueError(f"model '{name}': group must be one of {GROUPS}")
    if "nll" in losses and "sigma" not in outputs:
        raise ValueError(f"model '{name}': loss 'nll' needs a 'sigma' output")
    if "sequence" in protocols and "frames" not in outputs:
        raise ValueError(f"model '{name}': protocol 'sequence' needs a 'frames' output")

    def deco(factory: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        if name in _REGISTRY:
            raise ValueError(f"model '{name}' is already registered")
        _REGISTRY[name] = ModelInfo(name, factory, display or name, group, tuple(outputs), tuple(losses),
                                    tuple(protocols), cost_rank, dict(original_protocol or {}), table_order,
                                    tuple(inputs), built_from_runs)
        return factory
    return deco


def unregister_model(name: str) -> None:
    """Remove a model (tests that register their own)."""
    _REGISTRY.pop(name, None)


def model_info(name: str) -> ModelInfo:
    if name not in _REGISTRY:
        raise UsageError(f"unknown model {name}; registered: {', '.join(list_models())}")
    return _REGISTRY[name]


def create_model(name: str, **kwargs) -> nn.Module:
    """The registered model ``name`` built from its arguments; ``frame="canonical"`` wraps it in EqNIO's canonical
    yaw frame (ckanio/models/canonical.py), ``frame="device"`` in the device's heading frame
    (ckanio/models/device_frame.py), ``frame="world"`` (or none) is the model as published;
    ``amplitude="normalized"`` hands it windows with the step amplitude taken out (ckanio/models/amplitude.py;
    ``"bounce"``: scaled to the window's own bounce);
    ``head="polar"`` gives it one more output, read as the speed beside a unit direction (ckanio/models/polar.py)."""
    info = model_info(name)
    frame = kwargs.pop("frame", "world")
    from ckanio.models import polar as polar_head
    head = kwargs.pop("head", "vector")
    if head not in polar_head.HEADS:
        raise UsageError(f"model argument head must be vector or polar, got {head!r}")
    from ckanio.models import amplitude as amplitude_wrapper
    amplitude = kwargs.pop("amplitude", "raw")
    if amplitude not in amplitude_wrapper.AMPLITUDES:
        raise UsageError(f"model argument amplitude must be raw, normalized or bounce, got {amplitude!r}")
    hidden = kwargs.pop("frame_hidden", None)
    pool = kwargs.pop("frame_pool", None)
    if frame not in ("world", "canonical", "device"):
        raise UsageError(f"model argument frame must be world, canonical or device, got {frame!r}")
    for key, value in (("frame_hidden", hidden), ("frame_pool", pool)):
        if value is not None and (frame != "canonical" or not isinstance(value, int) or value < 1):
            raise UsageError(f"model argument {key} needs frame canonical and a positive integer, got {value!r}")
    if head == "polar":
        if "sigma" in info.outputs:
            raise UsageError(f"model {name} has a sigma output (the NLL); head polar gives a speed and a direction, "
                             "no sigma")
        kwargs["out_dim"] = kwargs.get("out_dim", 2) + 1
    model = info.factory(**kwargs)
    if head == "polar":
        if hasattr(model, "calibrate"):
            raise UsageError(f"model {name} is a closed form with its own speed and heading; head polar is for "
                             "learned models")
        model = polar_head.wrap(model)
    if frame == "canonical":
        from ckanio.models.canonical import FRAME_HIDDEN, wrap
        model = wrap(model, info.inputs, hidden or FRAME_HIDDEN, pool or 1)
    if frame == "device":
        if hasattr(model, "calibrate"):
            raise UsageError(f"model {name} is a closed form with its own heading; frame device is for learned models")
        from ckanio.models import device_frame
        model = device_frame.wrap(model, info.inputs, kwargs.get("window", 200))
    if amplitude in amplitude_wrapper.WRAPPED:
        if hasattr(model, "calibrate"):
            raise UsageError(f"model {name} reads the step's amplitude by design (its closed form); "
                             f"amplitude {amplitude} is for learned models")
        model = amplitude_wrapper.wrap(model, amplitude)
    return model


def list_models(group: str | None = None, built_from_runs: bool = False) -> list[str]:
    """Registered trainable names (of one group), in Table 1's row order; ``built_from_runs`` adds the models built
    from trained runs (the seed ensemble)."""
    infos = [i for i in _REGISTRY.values()
             if (group is None or i.group == group) and (built_from_runs or not i.built_from_runs)]
    return [i.name for i in sorted(infos, key=lambda i: (i.table_order, i.name))]


def sigma_variant(name: str) -> str | None:
    """The registered variant of ``name`` with a sigma output for the Gaussian NLL ("ckanio" -> "ckanio-sigma"), or
    None where there is none."""
    variant = f"{name}-sigma"
    return variant if variant in _REGISTRY else None


def display_name(name: str) -> str:
    """The display name of a registered model; the name itself for one not (or no longer) registered."""
    return _REGISTRY[name].display if name in _REGISTRY else name
