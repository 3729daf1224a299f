"""A seed ensemble: the mean velocity of M trained runs of one method (``workbench ensemble RUN RUN ... --out DIR``,
ckanio/engine/ensemble.py builds its run folder from theirs).

    v_m = member_m(x)            (B, D) m/s, world frame: each member as it was trained (its own input statistics,
                                 wrappers and head: the state dict keeps them under ``members.<m>.``)
    v   = 1/M sum_m v_m          (B, D) m/s

The mean of the members' velocity vectors, not of their speeds: the ensemble is a model like any other (its output is
a velocity), so heading fusion (ckanio/eval/heading_fusion.py) reads its speed and direction as it reads one model's.
Where the members' directions disagree the mean vector is shorter than their mean speed (by the cosine of the spread);
docs/an-ensemble-of-seeds.md measures both forms on the real walks.

Why (issue "Real phones, round two"): on the four OxIOD walks the demo's method's seeds lie 0.1-0.8 m apart per walk
(docs/the-demo-on-real-walks.md); the errors of seeds are partly independent, and their mean removes that part. Our
choice: no paper in Table 1 ensembles; it is the plainest way to spend more training on one method.

Every member must take the same input (the window, its history, the device's heading): the ensemble has the members'
common ``context_windows``, ``per_window_input`` and ``reads_device_heading``, and nothing else of theirs (no
``eksa``, ``finish`` or sigma: what would it show of M models?); ``named_modules`` lists every member's layers.
A model in the canonical frame is refused (each member has its own frame). Not trainable: ``list_models()`` leaves it
out (``built_from_runs``), ``workbench train --model ensemble`` is refused.
"""

from __future__ import annotations

import torch
import torch.nn as nn

from ckanio.models.registry import create_model, register_model
from ckanio.utils.errors import UsageError

NAME = "ensemble"
SHARED = ("context_windows", "per_window_input", "reads_device_heading")
"""The input attributes every member must agree on, and the only ones of theirs the ensemble has."""
_DEFAULTS = {"context_windows": 1, "per_window_input": False, "reads_device_heading": False}


class EnsembleModel(nn.Module):
    canonical = False

    def __init__(self, members: list[nn.Module]) -> None:
        super().__init__()
        if len(members) < 2:
            raise UsageError(f"an ensemble needs at least 2 members, got {len(members)}")
        if any(getattr(m, "canonical", False) for m in members):
            raise UsageError("a model in the canonical frame has a frame of its own per member; "
                             "an ensemble of them is not offered")
        for key in SHARED:
            values = {getattr(m, key, _DEFAULTS[key]) for m in members}
            if len(values) > 1:
                raise UsageError(f"the ensemble's members disagree on {key} ({sorted(map(str, values))}): "
                                 "they must read the same input")
            setattr(self, key, values.pop())
        self.members = nn.ModuleList(members)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C, L) windows -> (B, D) the members' mean velocity, m/s."""
        return torch.stack([m(x) for m in self.members]).mean(0)


@register_model(NAME, display="seed ensemble", built_from_runs=True)
def ensemble(members: list[dict] | None = None) -> EnsembleModel:
    """``members``: one {"name": model, "args": its model arguments} per member, as their config.json records them."""
    if not members:
        raise UsageError("an ensemble is built from trained runs, not trained: "
                         "workbench ensemble RUN RUN ... --out DIR")
    try:
        built = [create_model(m["name"], **m.get("args", {})) for m in members]
    except (KeyError, TypeError) as e:
        raise UsageError(f"an ensemble member must be {{'name': ..., 'args': {{...}}}} ({e})") from None
    return EnsembleModel(built)
