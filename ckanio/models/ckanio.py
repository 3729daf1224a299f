"""CKANIO = input normaliser -> ResCKAN -> EKSA -> MLP head -> velocity (paper, Fig. 1).

Shapes for the defaults (window W = 200, 6 channels, 2-D velocity):
    x (B, 6, 200) -> normalise -> stem ChebyKAN k7/s2 (B, 32, 100)
    -> ResCKAN stage 1 (B, 32, 100) -> stage 2 s2 (B, 64, 50) -> stage 3 s2 (B, 128, 25) = X_R
    -> transpose (B, 25, 128) -> EKSA (B, 25, 128) -> flatten (B, 3200) -> MLP 256 -> (B, 2)

Choices the paper leaves open (each a config field; the measurements are in docs/design.md):
- Input normalisation: per-channel standardisation with training-set mean/std, stored as buffers.
  Without it tanh saturates on world-frame acc z (gravity, 9.8 m/s^2 -> tanh = 1.0 in float32).
- Normalisation inside blocks: BatchNorm after every ChebyKAN layer, which keeps the next
  layer's tanh input near unit scale.
- Depth and widths: three stages (32, 64, 128) of one block each; degree 4 (the paper's n = 4).
- Head: flatten + Linear 256 + GELU + dropout 0.2 + Linear, like RoNIN's flattening head.

Working forms beside the faithful one (the paper is silent on initialisation and has no base branch; docs/results.md,
"CKANIO that learns", measures each; ``recorded_args`` writes both into every run's model args):
- ``residual_init="zero"`` (the default since 2026-12-17, by measurement): the last BatchNorm of every ResCKAN block starts at gamma = 0, so each block starts as
  its shortcut (Goyal et al. 2017; torchvision's ``zero_init_residual``). "standard" (gamma = 1) starts every block
  as the sum of two unit-variance outputs, which feeds the next layer's tanh at sqrt(2) the scale per block.
- ``base_branch=True``: a silu base convolution beside the Chebyshev terms in every KAN layer (pykan, efficient-kan).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
import torch.nn as nn

from ckanio.models.layers.chebykan import ChebyKANConv1d
from ckanio.models.layers.eksa import EKSA
from ckanio.models.registry import register_model


class ResCKANBlock(nn.Module):
    """x -> KAN(k, stride) -> BN -> KAN(k) -> BN, plus a (1x1 conv + BN) shortcut when shapes change.

    The Chebyshev expansion replaces "convolution + fixed activation": no ReLU anywhere."""

    def __init__(self, in_ch: int, out_ch: int, stride: int, degree: int, kernel_size: int = 3,
                 method: str = "trig", residual_init: str = "standard", base: bool = False) -> None:
        super().__init__()
        self.kan1 = ChebyKANConv1d(in_ch, out_ch, kernel_size, stride, degree, method, base)
        self.bn1 = nn.BatchNorm1d(out_ch)
        self.kan2 = ChebyKANConv1d(out_ch, out_ch, kernel_size, 1, degree, method, base)
        self.bn2 = nn.BatchNorm1d(out_ch)
        if residual_init == "zero":  # the block starts as its shortcut
            nn.init.zeros_(self.bn2.weight)
        elif residual_init != "standard":
            raise ValueError(f"residual_init must be 'standard' or 'zero', got {residual_init!r}")
        self.shortcut = nn.Identity()
        if stride != 1 or in_ch != out_ch:
            self.shortcut = nn.Sequential(nn.Conv1d(in_ch, out_ch, 1, stride, bias=False), nn.BatchNorm1d(out_ch))

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B, C_in, L) -> (B, C_out, L / stride)
        return self.bn2(self.kan2(self.bn1(self.kan1(x)))) + self.shortcut(x)


@dataclass
class CKANIOConfig:
    in_channels: int = 6
    """[gyro_world, acc_world]."""
    out_dim: int = 2
    """2-D (horizontal) or 3-D velocity."""
    window: int = 200
    """Samples per window (the target's span)."""
    context_windows: int = 1
    """Windows per input: the target window and the ``context_windows - 1`` before it, end to end, so the network
    reads (in_channels, context_windows * window) and predicts the last window's mean velocity (the run plan sets
    ``WindowConfig.history`` from it, as for RNIN). 1 is the paper's form. Not in the paper: PDR reads 4 s for its
    step frequency (ckanio/models/pdr.py), and at 1 s its cadence-times-amplitude follows the hand-held speed of the
    synthetic walks far worse (docs/walking-short.md, "How much of the speed is in one second?")."""
    channels: tuple[int, ...] = (32, 64, 128)
    """Width of each ResCKAN stage; stages after the first halve the length."""
    blocks: tuple[int, ...] = (1, 1, 1)
    """ResCKAN blocks per stage."""
    degree: int = 4
    """Chebyshev degree n (the paper's n = 4)."""
    stem_kernel: int = 7
    kernel_size: int = 3
    chebyshev: str = "layout"
    """How T_n(tanh x) is evaluated; every choice is the same function, to float rounding (tests/test_chebykan*.py):
    "layout" (the default since 2026-12-17, by measurement: the recurrence written straight into the convolution's
    input, T_0 as a bias, a hand-written backward; ckanio/models/layers/chebykan_layout.py; benchmarks/kan_layout.py
    measures it against the rest), "trig" (the paper's eq. (3) literally, cos(n arccos tanh x)), "recurrence" (no
    arccos, through autograd), "fused" (the recurrence with a hand-written backward). Not part of a method's
    identity (ckanio/study/identity.py), like compile."""
    eksa: bool = True
    """False gives the paper's "w/o EKSA" ablation (ResCKAN straight into the head)."""
    eksa_order: int = 2
    eksa_normalize: str = "row"
    eksa_kernel: str = "paper"
    """EKSA's kernel (ckanio/models/layers/eksa_kernels.py): "paper" (eq. 8 literally; it averages), "essa" (the cited
    ESSAformer code), "taylor" (a true finite map of sum rho^2n/n!), "exact" (exp(rho^2), quadratic), "mean"."""
    eksa_taylor_dim: int = 8
    """With eksa_kernel "taylor": the width q and k are projected to before their tensor powers."""
    head_hidden: int = 256
    dropout: float = 0.2
    input_norm: bool = True
    """Standardise inputs with the stored training-set mean/std (False only for the ablation)."""
    residual_init: str = "zero"
    """"zero" (the default, chosen by measurement: the last BatchNorm of each ResCKAN block at gamma = 0, so every
    block starts as its shortcut) or "standard" (every BatchNorm at gamma = 1, the faithful reading: the paper says
    nothing about it; `--model-args residual_init standard`). benchmarks/learning_fixes.py, docs/results.md "CKANIO that
    learns": at the study's cell budget, over 3 seeds and both v3 columns, the standard start's best validation loss
    is 3.26x RoNIN ResNet's (its plateau), the zero start's 1.05x."""
    base_branch: bool = False
    """A silu base convolution beside the Chebyshev terms in every KAN layer (not in the paper's eq. 4)."""


class CKANIO(nn.Module):
    """(B, in_channels, context_windows * window) IMU features -> (B, out_dim) velocity in m/s."""

    def __init__(self, cfg: CKANIOConfig) -> None:
        super().__init__()
        self.cfg = cfg
        if not isinstance(cfg.context_windows, int) or cfg.context_windows < 1:
            raise ValueError(f"context_windows must be a positive integer, got {cfg.context_windows!r}")
        self.context_windows = cfg.context_windows
        self.register_buffer("input_mean", torch.zeros(cfg.in_channels))
        self.register_buffer("input_std", torch.ones(cfg.in_channels))
        c0 = cfg.channels[0]
        self.stem = nn.Sequential(
            ChebyKANConv1d(cfg.in_channels, c0, cfg.stem_kernel, 2, cfg.degree, cfg.chebyshev, cfg.base_branch),
            nn.BatchNorm1d(c0))
        layers, c_in = [], c0
        for stage, (c_out, n_blocks) in enumerate(zip(cfg.channels, cfg.blocks)):
            for b in range(n_blocks):
                stride = 2 if (stage > 0 and b == 0) else 1
                layers.append(ResCKANBlock(c_in, c_out, stride, cfg.degree, cfg.kernel_size, cfg.chebyshev,
                                           cfg.residual_init, cfg.base_branch))
                c_in = c_out
        self.resckan = nn.Sequential(*layers)
        self.length_r = self._length_after_backbone()
        self.eksa = (EKSA(c_in, cfg.eksa_order, cfg.eksa_normalize, cfg.eksa_kernel, cfg.eksa_taylor_dim)
                     if cfg.eksa else None)
        self.head = nn.Sequential(
            nn.Flatten(), nn.Linear(c_in * self.length_r, cfg.head_hidden), nn.GELU(), nn.Dropout(cfg.dropout),
            nn.Linear(cfg.head_hidden, cfg.out_dim))

    def _length_after_backbone(self) -> int:
        length = (self.cfg.window * self.cfg.context_windows + 2 * (self.cfg.stem_kernel // 2) - self.cfg.stem_kernel) // 2 + 1
        for block in self.resckan:
            s, k = block.kan1.stride, block.kan1.kernel_size
            length = (length + 2 * (k // 2) - k) // s + 1
        return length

    def recorded_args(self) -> dict:
        """The working-form arguments every run records in its model args (so that ``compare`` names them and an
        old run, which had neither, migrates to the faithful values; ckanio/config/experiment.py)."""
        return {"residual_init": self.cfg.residual_init, "base_branch": self.cfg.base_branch}

    def set_input_stats(self, mean, std) -> None:
        """Per-channel standardisation from the training set, (in_channels,) each."""
        self.input_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.input_std.copy_(torch.as_tensor(std, dtype=torch.float32))

    def normalise(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C, W) standardised per channel (a per-sample map: ckanio/deploy/shared_prefix.py relies on it)."""
        if self.cfg.input_norm:
            x = (x - self.input_mean[:, None]) / self.input_std[:, None]
        return x

    def stages(self) -> list[nn.Module]:
        """The backbone's convolutional stages in order: the stem, then every ResCKAN block."""
        return [self.stem, *self.resckan]

    def backbone(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C, W) -> X_R (B, C_R, L_R)."""
        return self.resckan(self.stem(self.normalise(x)))

    def features(self, h: torch.Tensor, start: int) -> torch.Tensor:
        """The network from stage ``start`` on (``stages()``' index) up to the head: the rest of the backbone, EKSA.
        h: the output of stage start - 1 (the normalised input for 0), (B, C, L) -> (B, L_R, C_R)."""
        for stage in self.stages()[start:]:
            h = stage(h)
        h = h.transpose(1, 2)   # (B, L_R, C_R) = X_R^T
        return self.eksa(h) if self.eksa is not None else h

    def finish(self, h: torch.Tensor, start: int) -> torch.Tensor:
        """``features`` then the head: (B, C, L) -> (B, out_dim)."""
        return self.head(self.features(h, start))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.finish(self.normalise(x), 0)


LOG_SIGMA_RANGE = (-5.0, 5.0)
"""As TLIO's (ckanio/models/tlio.py): log sigma clamped for stability."""


class CKANIOSigma(CKANIO):
    """CKANIO with a log-sigma output for TLIO's Gaussian NLL (``--loss nll``): one more Linear(head_hidden, out_dim)
    beside the head's last, reading the same hidden layer. Our form: TLIO gives its sigma a head of its own (a second
    FcBlock, 789k parameters at its size); sharing the hidden layer keeps CKANIO's model and cost (+514 parameters at
    the defaults), so a loss comparison changes the loss only. ``forward`` is CKANIO's; log sigma is clamped to
    LOG_SIGMA_RANGE."""

    def __init__(self, cfg: CKANIOConfig) -> None:
        super().__init__(cfg)
        self.log_sigma_head = nn.Linear(cfg.head_hidden, cfg.out_dim)

    def forward_with_sigma(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, out_dim) velocity and (B, out_dim) log sigma, m/s, from one pass."""
        z = self.head[:-1](self.features(self.normalise(x), 0))   # (B, head_hidden): flatten, Linear, GELU, dropout
        return self.head[-1](z), self.log_sigma_head(z).clamp(*LOG_SIGMA_RANGE)


def _config(**kwargs) -> CKANIOConfig:
    for key in ("channels", "blocks"):
        if key in kwargs:
            kwargs[key] = tuple(kwargs[key])
    return CKANIOConfig(**kwargs)


@register_model("ckanio", display="CKANIO", group="comparison", cost_rank=60, table_order=70)
def ckanio(**kwargs) -> CKANIO:
    """The full model: ResCKAN + EKSA + MLP head."""
    return CKANIO(_config(**kwargs))


@register_model("ckanio-noeksa", display="CKANIO (w/o EKSA)", group="ablation", cost_rank=10, table_order=80)
def ckanio_noeksa(**kwargs) -> CKANIO:
    """The paper's ablation "CKANIO (w/o EKSA)": ResCKAN + MLP head."""
    kwargs["eksa"] = False
    return CKANIO(_config(**kwargs))


@register_model("ckanio-sigma", display="CKANIO (σ head)", outputs=("velocity", "sigma"), losses=("mse", "nll"),
                cost_rank=60, table_order=71)
def ckanio_sigma(**kwargs) -> CKANIOSigma:
    """The full model with a log-sigma output (CKANIOSigma), for TLIO's Gaussian NLL."""
    return CKANIOSigma(_config(**kwargs))


def _variant(kernel: str):
    def factory(**kwargs) -> CKANIO:
        kwargs.setdefault("eksa_kernel", kernel)
        if kwargs["eksa_kernel"] != kernel:
            raise ValueError(f"model ckanio-{kernel} has eksa_kernel {kernel!r}; got {kwargs['eksa_kernel']!r}")
        return CKANIO(_config(**kwargs))
    factory.__doc__ = f"CKANIO with EKSA's {kernel!r} kernel (ckanio/models/layers/eksa_kernels.py)."
    return factory


# The EKSA kernels of the EKSA study as methods of the matrix ("extra": not in the default Table 1 matrix)
for _kernel, _display, _cost in (("essa", "CKANIO (ESSA kernel)", 61), ("taylor", "CKANIO (Taylor kernel)", 62),
                                 ("exact", "CKANIO (exact kernel)", 61), ("mean", "CKANIO (mean, no attention)", 59)):
    register_model(f"ckanio-{_kernel}", display=_display, cost_rank=_cost, table_order=75)(_variant(_kernel))


def config_dict(model: CKANIO) -> dict:
    """Plain-JSON args that rebuild ``model`` through create_model."""
    d = asdict(model.cfg)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
