"""EqNIO's canonical yaw frame (Jayanth et al., ICLR 2025), read from the authors' code (RoyinaJayanth/EqNIO, a
public copy: harsh-sutariya/EqNIO, RONIN/source/model_resnet1d_eq_frame_o2.py and ronin_resnet.py
``preprocess_eq_o2_frame``): a small O(2)-equivariant network predicts, from a gravity-aligned IMU window, an
orthonormal 2-D frame F; the window is expressed in F, any network predicts there, and its output is rotated back.

Frames and units. World frame: gravity-aligned, z up, arbitrary yaw (ckanio's convention). The group is O(2)
acting on the horizontal plane: a rotation about z, or a mirror through a vertical plane (det -1). Under an element
G (2 x 2, extended to 3-D as diag(G, 1)):
- acceleration (m/s^2) is a vector: a_xy -> G a_xy, a_z -> a_z;
- angular rate (rad/s) is a pseudo-vector: w -> det(G) diag(G, 1) w (a mirror turns a left turn into a right one);
- a device axis in the world frame (PDR's forward axis) is a vector like acceleration.

The frame network's input, as EqNIO: the gyro is made into two true vectors by cross products,
v1 = w x flip(w) (flip: w_xy turned by +90 degrees, z dropped) and v2 = w x v1, each scaled to |w|; the
horizontal vectors are a_xy, v1_xy, v2_xy (B, T, 2, 3) and the nine invariant scalars a_z, v1_z, v2_z,
|a_xy|, |v1_xy|, |v2_xy|, a.v1, v1.v2, a.v2 (B, T, 9). Where w_xy = 0, EqNIO substitutes the x axis (which is
not equivariant); here v1 and v2 are then zero, which is.

The network (EqNIO's ``Eq_Motion_Model_o2``, its ``resnet18_eq_frame_o2`` sizes: 64 vector and 64 scalar
channels, 2 convolution blocks, kernel 32 over time): vector-neuron linear maps (channel mixing without bias,
which commutes with G), a gated non-linearity (the vectors' norms and the scalars through a linear map, ReLU and
LayerNorm; the first outputs scale each vector along its own direction), temporal convolutions applied to both
components alike (replicate padding), vector LayerNorm (on the norms), a mean over time, an MLP of the same layers
and two output vectors u1, u2. Gram-Schmidt makes them the rows of F (B, 2, 2): F is orthonormal and det F = +-1,
so F(G x) = F(x) G^T for every G in O(2), mirrors included: the reflection is handled, as in EqNIO, by a frame that
may itself be a mirror (two output vectors, not one angle).

Canonicalisation: vectors x_xy -> F x_xy; the gyro -> det(F) diag(F, 1) w. This is EqNIO's reconstruction
cross(F v1, F v2) / |v1| in closed form (the same numbers; tests/test_canonical_frame.py checks both). The
inner network's horizontal output is mapped back by F^T.
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

EPS = 1e-7
DIRECTION_EPS = 0.3
"""Where the network takes a hidden vector's direction it uses v / sqrt(|v|^2 + DIRECTION_EPS^2), not EqNIO's
v / max(|v|, 1e-6): the same equivariance (a function of the norm times the vector), but a vector channel whose
norm nearly cancels no longer turns float32 rounding into an O(1) direction. Measured with EqNIO's form on
synthetic walk windows (untrained CKANIO in the frame): frame error after a yaw of 1.7 rad up to 0.15 (median
5e-6); with this one every backend stays within the tests' 1e-4 (tests/test_canonical_frame.py)."""


def _direction(v: torch.Tensor) -> torch.Tensor:
    """v (..., 2, C) -> v / sqrt(|v|^2 + eps^2), per vector."""
    return v * torch.rsqrt((v * v).sum(-2, keepdim=True) + DIRECTION_EPS ** 2)


def o2_features(gyro: torch.Tensor, acc: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """gyro, acc (B, 3, T) world frame -> vectors (B, T, 2, 3) [a, v1, v2] and invariant scalars (B, T, 9)."""
    w, a = gyro.transpose(1, 2), acc.transpose(1, 2)                        # (B, T, 3)
    flip = torch.stack([-w[..., 1], w[..., 0], torch.zeros_like(w[..., 0])], -1)
    v1 = torch.linalg.cross(w, flip, dim=-1)
    v2 = torch.linalg.cross(w, v1, dim=-1)
    norm = w.norm(dim=-1, keepdim=True)
    v1 = v1 * norm / v1.norm(dim=-1, keepdim=True).clamp(min=EPS)
    v2 = v2 * norm / v2.norm(dim=-1, keepdim=True).clamp(min=EPS)
    axy, v1xy, v2xy = a[..., :2], v1[..., :2], v2[..., :2]
    vectors = torch.stack([axy, v1xy, v2xy], -1)                             # (B, T, 2, 3)
    dot = lambda p, q: (p * q).sum(-1)  # noqa: E731
    scalars = torch.stack([a[..., 2], v1[..., 2], v2[..., 2], axy.norm(dim=-1), v1xy.norm(dim=-1),
                           v2xy.norm(dim=-1), dot(axy, v1xy), dot(v1xy, v2xy), dot(axy, v2xy)], -1)
    return vectors, scalars


class _LayerNorm(nn.Module):
    """LayerNorm over the last axis with a learnable gain and a fixed zero shift (EqNIO's)."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.gamma = nn.Parameter(torch.ones(dim))
        self.register_buffer("beta", torch.zeros(dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.layer_norm(x, x.shape[-1:], self.gamma, self.beta)


class _VectorNorm(nn.Module):
    """Vector LayerNorm: each vector keeps its direction; its norm goes through LayerNorm over channels."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.ln = _LayerNorm(dim)

    def forward(self, v: torch.Tensor) -> torch.Tensor:                    # (..., 2, C)
        return _direction(v) * self.ln(v.norm(dim=-2)).unsqueeze(-2)


class _Gate(nn.Module):
    """The gated non-linearity: [|v|, s] -> Linear -> ReLU -> LayerNorm; the first C outputs scale the vectors along
    their own directions, the rest are the new scalars."""

    def __init__(self, c: int, cs_in: int, cs_out: int) -> None:
        super().__init__()
        self.c, self.cs_out = c, cs_out
        self.linear = nn.Linear(c + cs_in, c + cs_out, bias=False)
        self.ln = _LayerNorm(c + cs_out)

    def forward(self, v: torch.Tensor, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        n = v.norm(dim=-2)
        x = self.ln(F.relu(self.linear(torch.cat([n, s], -1))))
        v = x[..., :self.c].unsqueeze(-2) * _direction(v)
        return v, x[..., self.c:]


class _TemporalConv(nn.Module):
    """A convolution over time (kernel k, 'same', replicate padding, no bias) of the vector channels, the same for
    both components, and of the scalar channels."""

    def __init__(self, c: int, cs: int, kernel: int) -> None:
        super().__init__()
        self.kernel = kernel
        self.vec = nn.Conv1d(c, c, kernel, bias=False)
        self.sca = nn.Conv1d(cs, cs, kernel, bias=False)

    def _same(self, x: torch.Tensor, conv: nn.Conv1d) -> torch.Tensor:     # (N, C, T)
        left = (self.kernel - 1) // 2
        return conv(F.pad(x, (left, self.kernel - 1 - left), mode="replicate"))

    def forward(self, v: torch.Tensor, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, t, _, c = v.shape                                                 # (B, T, 2, C)
        vv = self._same(v.permute(0, 2, 3, 1).reshape(b * 2, c, t), self.vec)
        v = vv.reshape(b, 2, c, t).permute(0, 3, 1, 2)
        s = self._same(s.transpose(1, 2), self.sca).transpose(1, 2)
        return v, s


class FrameNet(nn.Module):
    """IMU window -> canonical frame. ``forward(gyro, acc)``: (B, 3, T) each, world frame -> F (B, 2, 2) whose
    rows are the frame's axes in world coordinates (orthonormal, det +-1)."""

    def __init__(self, hidden: int = 64, scalar_hidden: int = 64, depth: int = 2, kernel: int = 32) -> None:
        super().__init__()
        self.lin0_v = nn.Linear(3, hidden, bias=False)
        self.lin0_s = nn.Linear(9, scalar_hidden, bias=False)
        self.gate0 = _Gate(hidden, scalar_hidden, scalar_hidden)
        self.blocks = nn.ModuleList(
            nn.ModuleList([_TemporalConv(hidden, scalar_hidden, kernel), _Gate(hidden, scalar_hidden, scalar_hidden),
                           _VectorNorm(hidden), _LayerNorm(scalar_hidden)]) for _ in range(depth))
        self.lin1_v = nn.Linear(hidden, hidden, bias=False)
        self.lin1_s = nn.Linear(scalar_hidden, scalar_hidden, bias=False)
        self.gate1 = _Gate(hidden, scalar_hidden, 0)
        self.lin2_v = nn.Linear(hidden, hidden, bias=False)
        self.norm_v = _VectorNorm(hidden)
        self.out_v = nn.Linear(hidden, 2, bias=False)

    def forward(self, gyro: torch.Tensor, acc: torch.Tensor) -> torch.Tensor:
        v, s = o2_features(gyro, acc)
        v, s = self.gate0(self.lin0_v(v), self.lin0_s(s))
        for conv, gate, vnorm, snorm in self.blocks:
            v, s = gate(*conv(v, s))
            v, s = vnorm(v), snorm(s)
        v, s = v.mean(1), s.mean(1)                                          # (B, 2, C), (B, Cs): over time
        v, _ = self.gate1(self.lin1_v(v), self.lin1_s(s))
        u = self.out_v(self.norm_v(self.lin2_v(v)))                          # (B, 2, 2): columns u1, u2
        return gram_schmidt(u[..., 0], u[..., 1])


def gram_schmidt(u1: torch.Tensor, u2: torch.Tensor) -> torch.Tensor:
    """Two 2-D vectors (B, 2) -> the orthonormal frame (B, 2, 2) with rows e1 = u1/|u1| and e2 = the unit part of u2
    orthogonal to e1 (det +1 or -1, as the vectors' orientation)."""
    e1 = u1 / u1.norm(dim=-1, keepdim=True).clamp(min=EPS)
    e2 = u2 - (u2 * e1).sum(-1, keepdim=True) * e1
    e2 = e2 / e2.norm(dim=-1, keepdim=True).clamp(min=EPS)
    return torch.stack([e1, e2], 1)


def frame_det(frame: torch.Tensor) -> torch.Tensor:
    """det of (B, 2, 2) frames -> (B,) (+1 a rotation, -1 a mirror)."""
    return frame[:, 0, 0] * frame[:, 1, 1] - frame[:, 0, 1] * frame[:, 1, 0]


def to_frame(x: torch.Tensor, frame: torch.Tensor, kinds: tuple[str, ...]) -> torch.Tensor:
    """Express world-frame channel triples in the frame. x (B, 3K, T); ``kinds`` one per triple: "vector" (x_xy ->
    F x_xy) or "pseudo" (the gyro: w -> det(F) diag(F, 1) w)."""
    det = frame_det(frame)[:, None, None]
    out = []
    for k, kind in enumerate(kinds):
        xyz = x[:, 3 * k:3 * k + 3]
        xy = torch.einsum("bij,bjt->bit", frame, xyz[:, :2])
        z = xyz[:, 2:3]
        if kind == "pseudo":
            xy, z = det * xy, det * z
        out += [xy, z]
    return torch.cat(out, 1)


def from_frame(v: torch.Tensor, frame: torch.Tensor) -> torch.Tensor:
    """A frame-coordinate output back to the world: the first two components by F^T, the rest (vertical) kept.
    v (B, D) or (B, W, D), D >= 2."""
    xy = v[..., :2]
    world = torch.einsum("bji,bj->bi", frame, xy) if v.ndim == 2 else torch.einsum("bji,bwj->bwi", frame, xy)
    return torch.cat([world, v[..., 2:]], -1)
