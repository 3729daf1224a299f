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

Read at rotations (``workbench ensemble RUN [RUN ...] --rotations K``; K = 1 is the plain mean above): each member
also reads every window turned about gravity by theta_k = 2 pi k / K, and its velocity is turned back,

    v = 1/(M K) sum_m sum_k R_k^T member_m(R_k x)      R_k the turn by theta_k about z, applied to each 3-channel
                                                        vector of x (every input channel is a world-frame vector:
                                                        gyro, acc, the device's axis, its heading) and to v's x, y

which is equivariant under the K turns exactly (v(R_j x) = R_j v(x), what frame averaging over a group gives: Puny et
al., ICLR 2022), whatever the members; one run at K > 1 is a model too. Why (round fifteen,
docs/read-at-every-heading.md): trained with random yaw, the demo's method's speed still depends on the world-frame
direction of its input by 1-3 % of the speed, the same way over a whole real walk and differently for each seed;
walking laps, that error adds up lap after lap, and it is most of the ATE the speeds cause on the OxIOD walks.

And their mirrors (``--mirrors``): the group is then the K turns and the K turns after a mirror through the vertical
xz plane, S = diag(1, -1) on x, y (the dihedral group of 2K elements, G_k,s = R_k S^s, s 0 or 1),

    v = 1/(2 M K) sum_m sum_k sum_{s in 0,1} G^T member_m(G x)      G = R_k S^s

with the gyro a pseudo-vector (w -> det(G) diag(G, 1) w: a mirrored walker turning left turns right) and every other
channel a vector (canonical_frame.to_frame). A mirrored walk is a walk (the mirror image of a walker holding the
phone in the other hand); the average cannot tell a left turn from a right one, so a speed error that follows the turn's
sense (a lap walked one way round adds it up) is averaged out. Our choice (round sixteen, docs/turns-and-mirrors.md):
measured on the real walks beside the turns alone: a tie with them over the demo's 9 seeds, so
not what the demo reads.

Every member must take the same input (the window, its history, the device's heading): the ensemble has the members'
common ``context_windows``, ``per_window_input`` and ``reads_device_heading``, and nothing else of theirs (no
``eksa``, ``finish`` or sigma: what would it show of M models?); ``named_modules`` lists every member's layers.
A model in the canonical frame is refused (each member has its own frame). Not trainable: ``list_models()`` leaves it
out (``built_from_runs``), ``workbench train --model ensemble`` is refused.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn

from ckanio.models.layers.canonical_frame import from_frame, to_frame
from ckanio.models.registry import create_model, register_model
from ckanio.utils.errors import UsageError

NAME = "ensemble"
SHARED = ("context_windows", "per_window_input", "reads_device_heading")
"""The input attributes every member must agree on, and the only ones of theirs the ensemble has."""
_DEFAULTS = {"context_windows": 1, "per_window_input": False, "reads_device_heading": False}


def turn_frame(theta: float, batch: int, like: torch.Tensor) -> torch.Tensor:
    """(batch, 2, 2) the turn by ``theta`` rad about z, as the frame ckanio/models/layers/canonical_frame.py expresses
    vectors in (its x_xy -> F x_xy and F^T back are the turn and its inverse)."""
    c, s = math.cos(theta), math.sin(theta)
    return torch.tensor([[c, -s], [s, c]], dtype=like.dtype, device=like.device).expand(batch, 2, 2)


def group_frame(theta: float, mirrored: bool, batch: int, like: torch.Tensor) -> torch.Tensor:
    """(batch, 2, 2) G = R(theta) S^m: the turn by ``theta`` after, where ``mirrored``, the mirror S = diag(1, -1)."""
    f = turn_frame(theta, batch, like)
    return f * torch.tensor([1.0, -1.0], dtype=like.dtype, device=like.device) if mirrored else f


def kinds(channels: int) -> tuple[str, ...]:
    """How each channel triple of a window transforms (ckanio/data/windows.py: the gyro first, a pseudo-vector; then
    the acceleration and any device axis, vectors)."""
    return ("pseudo",) + ("vector",) * (channels // 3 - 1)


def turned(x: torch.Tensor, theta: float, mirrored: bool = False) -> torch.Tensor:
    """(B, C, L) windows (C a multiple of 3: world-frame vectors) with each vector's x, y turned by ``theta`` (rad),
    after a mirror through the xz plane where ``mirrored`` (the gyro, a pseudo-vector, then flips sign as well; under a
    proper rotation it turns as a vector)."""
    return to_frame(x, group_frame(theta, mirrored, x.shape[0], x), kinds(x.shape[1]))


def turned_back(v: torch.Tensor, theta: float, mirrored: bool = False) -> torch.Tensor:
    """(B, D) velocities (D 2 or 3) with x, y turned by ``-theta`` (then mirrored back where ``mirrored``)."""
    return from_frame(v, group_frame(theta, mirrored, v.shape[0], v))


def reading(rotations: int, mirrors: bool = False) -> str:
    """How a model is read, in words: "" (once), " at 4 rotations", " at 4 rotations and their mirrors", " and its
    mirror" (one turn)."""
    at = f" at {rotations} rotations" if rotations > 1 else ""
    return at + ((" and their mirrors" if rotations > 1 else " and its mirror") if mirrors else "")


def check_turn_count(rotations: int, option: str = "--rotations") -> None:
    """UsageError unless ``rotations`` is a positive integer (1: the model read once); ``option`` names the setting."""
    if isinstance(rotations, bool) or not isinstance(rotations, int) or rotations < 1:
        raise UsageError(f"{option} must be a positive integer, got {rotations!r}")


def check_rotations(rotations: int, members: int, mirrors: bool = False) -> None:
    """UsageError unless ``rotations`` is a positive integer and there are 2 members or more, or rotations or mirrors
    to read."""
    check_turn_count(rotations)
    if members < 2 and rotations < 2 and not mirrors:
        raise UsageError(f"an ensemble needs at least 2 members, --rotations of at least 2 or --mirrors, "
                         f"got {members} run(s)")


class EnsembleModel(nn.Module):
    canonical = False

    def __init__(self, members: list[nn.Module], rotations: int = 1, mirrors: bool = False) -> None:
        super().__init__()
        check_rotations(rotations, len(members), mirrors=mirrors)
        self.rotations, self.mirrors = rotations, bool(mirrors)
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
        """(B, C, L) windows -> (B, D) the members' mean velocity over the rotations (and mirrors), m/s."""
        if self.rotations == 1 and not self.mirrors:
            return torch.stack([m(x) for m in self.members]).mean(0)
        if x.shape[1] % 3:
            raise UsageError(f"rotations turn world-frame vectors: {x.shape[1]} input channels are not 3-vectors")
        group = [(2 * math.pi * k / self.rotations, s) for k in range(self.rotations)
                 for s in ((False, True) if self.mirrors else (False,))]
        return torch.stack([turned_back(m(turned(x, th, s)), th, s) for th, s in group for m in self.members]).mean(0)


@register_model(NAME, display="seed ensemble", built_from_runs=True)
def ensemble(members: list[dict] | None = None, rotations: int = 1, mirrors: bool = False) -> EnsembleModel:
    """``members``: one {"name": model, "args": its model arguments} per member, as their config.json records them;
    ``rotations``: K of the module doc (1: none); ``mirrors``: each turn also read mirrored."""
    if not members:
        raise UsageError("an ensemble is built from trained runs, not trained: "
                         "workbench ensemble RUN RUN ... --out DIR")
    try:
        built = [create_model(m["name"], **m.get("args", {})) for m in members]
    except (KeyError, TypeError) as e:
        raise UsageError(f"an ensemble member must be {{'name': ..., 'args': {{...}}}} ({e})") from None
    return EnsembleModel(built, rotations, mirrors)
