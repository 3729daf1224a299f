"""The Chebyshev basis written straight into the convolution's input layout (``chebyshev="layout"``; the inference
copy always). Exact: the same polynomials as the paper's eq. (3), to float rounding.

The Chebyshev-KAN convolution (chebykan.py) convolves the stack T_0..T_n(tanh x) with its kernels. Built the plain
way (a list of terms, ``torch.stack``, a slice without T_0, a flatten) that stack is written and copied several times
over, and at inference batch sizes it is most of CKANIO's time, not the convolution (docs/performance.md). Here:

- Terms are written once, each into its slice of one (B, n, C, L) buffer, which viewed as (B, n*C, L) is the
  convolution's input: channel (i-1)*C + c holds term i of input channel c (term-major, so each slice is one
  contiguous block per window). The kernel is permuted to match; the layer's own weight keeps its (c, i) order.
- T_0 = 1 is not convolved: its share is a per-position bias, conv(ones, sum_c W[:, c, 0]), which differs from a
  constant only where the kernel reaches the zero padding. 1/(n+1) fewer multiply-adds (20 % at n = 4).
- The terms are sign-alternated, P_i = s_i T_i with s = (+1, +1, -1, -1, +1, +1, ...) (s_i = -s_{i-2}), because then
  the three-term recurrence T_i = 2u T_{i-1} - T_{i-2} becomes P_i = P_{i-2} + (2 s_i s_{i-1}) u P_{i-1}: one fused
  multiply-add (``torch.addcmul``) per term, written in place. The signs go into the kernel (W_i s_i), so the
  convolution's result is that of eq. (4).
- u = tanh x is computed as 2 sigmoid(2x) - 1 (the same function; float32 results within 2e-7 of torch.tanh, and
  sigmoid is ~3.5x cheaper than tanh on an AVX2 CPU, 2026-12-17).
- Backward by hand (``_LayoutBasis``): dP_i/du = s_i i U_{i-1}(u) with the second-kind polynomials U, themselves
  sign-alternated the same way; du/dx = 1 - u^2. It keeps only the buffer (which the convolution keeps anyway).

Under tracing, ONNX export and torch.compile the same recurrence runs functionally (``layout_basis``), so the graph
is exportable and inductor fuses it. Shapes: x (B, C, L) -> (B, n*C, L); u = tanh x.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def signs(degree: int) -> list[float]:
    """s_0..s_degree: +1, +1, -1, -1, +1, +1, ... (s_i = -s_{i-2})."""
    s = [1.0, 1.0]
    while len(s) < degree + 1:
        s.append(-s[-2])
    return s[: degree + 1]


def _functional(u: torch.Tensor, degree: int) -> torch.Tensor:
    """P_1..P_n of u as a stack, by the same recurrence: (B, C, L) -> (B, n, C, L)."""
    s = signs(degree)
    terms = [u]
    if degree >= 2:
        terms.append(1 - 2 * u * u)
    for i in range(3, degree + 1):
        terms.append(terms[-2] + (2 * s[i] * s[i - 1]) * u * terms[-1])
    return torch.stack(terms, dim=1)


def _fill(term, x: torch.Tensor, degree: int) -> None:
    """P_1..P_n of tanh x written in place: ``term(i)`` is the slice for P_{i+1}, shaped like ``x``."""
    s = signs(degree)
    u = term(0)  # u = tanh x = 2 sigmoid(2x) - 1, in place: sigmoid is ~3.5x cheaper than tanh on this CPU
    torch.sigmoid(torch.mul(x, 2.0, out=u), out=u).mul_(2.0).sub_(1.0)
    if degree >= 2:
        torch.addcmul(torch.ones((), dtype=x.dtype, device=x.device), u, u, value=-2.0, out=term(1))
    for i in range(3, degree + 1):
        torch.addcmul(term(i - 3), u, term(i - 2), value=2.0 * s[i] * s[i - 1], out=term(i - 1))


@torch.no_grad()
def _write(x: torch.Tensor, degree: int) -> torch.Tensor:
    """P_1..P_n of tanh x written in place into one (B, n, C, L) buffer (u = P_1 in its first slice)."""
    b, c, length = x.shape
    out = torch.empty(b, degree, c, length, dtype=x.dtype, device=x.device)
    _fill(lambda i: out[:, i], x, degree)
    return out


@torch.no_grad()
def nwc_basis(x: torch.Tensor, degree: int, out: torch.Tensor | None = None) -> torch.Tensor:
    """The writer's terms in channels-last memory, for the inference copy's channels-last convolution
    (ckanio/deploy/channels_last.py): x (B, C, L), any memory layout -> (B, n*C, 1, L) whose memory is (B, L, n, C),
    channel (i-1)*C + c as in ``layout_basis``. ``out``: a (B, L, n, C) buffer to write into (the inference copy
    reuses one per layer: ckanio/deploy/fold.py says why)."""
    b, c, length = x.shape
    if out is None:
        out = torch.empty(b, length, degree, c, dtype=x.dtype, device=x.device)
    _fill(lambda i: out[:, :, i], x.transpose(1, 2), degree)
    return out.view(b, length, degree * c).permute(0, 2, 1).unsqueeze(2)


class _LayoutBasis(torch.autograd.Function):
    """x (B, C, L) -> P_1..P_n(tanh x) (B, n, C, L), with the backward of the module doc."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, degree: int) -> torch.Tensor:
        out = _write(x, degree)
        ctx.save_for_backward(out)
        ctx.degree = degree
        return out

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        (out,) = ctx.saved_tensors
        n, s = ctx.degree, signs(ctx.degree)
        u = out[:, 0]
        gu = grad[:, 0].clone()                                  # dP_1/du = s_1 * 1 * U_0 = 1
        v_prev, v_cur = torch.ones((), dtype=u.dtype, device=u.device), 2 * u  # V_0 = 1, V_1 = 2u (V_i = s_i U_i)
        for i in range(2, n + 1):                                # dP_i/du = s_i i U_{i-1} = s_i i s_{i-1} V_{i-1}
            gu.addcmul_(grad[:, i - 1], v_cur, value=s[i] * i * s[i - 1])
            if i < n:                                            # V_i = V_{i-2} + 2 s_i s_{i-1} u V_{i-1}
                v_prev, v_cur = v_cur, torch.addcmul(v_prev, u, v_cur, value=2.0 * s[i] * s[i - 1])
        return gu.mul_(1 - u * u), None


def layout_basis(x: torch.Tensor, degree: int) -> torch.Tensor:
    """P_1..P_n(tanh x) as the convolution's input: (B, C, L) -> (B, n*C, L), channel (i-1)*C + c."""
    b, c, length = x.shape
    if torch.jit.is_tracing() or torch.compiler.is_compiling() or torch.onnx.is_in_onnx_export():
        p = _functional(torch.tanh(x), degree)
    elif torch.is_grad_enabled() and x.requires_grad:
        p = _LayoutBasis.apply(x, degree)
    else:
        p = _write(x, degree)
    return p.view(b, degree * c, length)


def layout_kernel(weight: torch.Tensor, in_channels: int, degree: int) -> torch.Tensor:
    """The layer's (C_out, C_in*(n+1), k) kernel, channel c*(n+1)+i, as the layout's (C_out, n*C_in, k): T_0 dropped,
    W_i s_i, term-major."""
    c_out, _, k = weight.shape
    w = weight.view(c_out, in_channels, degree + 1, k)[:, :, 1:]
    s = weight.new_ones(degree)  # s_1..s_n: positions 1, 2 (mod 4) are -1
    s[1::4] = -1.0
    s[2::4] = -1.0
    return (w * s.view(1, 1, -1, 1)).transpose(1, 2).reshape(c_out, degree * in_channels, k)


def t0_kernel(weight: torch.Tensor, in_channels: int, degree: int) -> torch.Tensor:
    """(C_out, 1, k): sum over input channels of T_0's kernels (T_0 = 1 on every channel)."""
    c_out, _, k = weight.shape
    return weight.view(c_out, in_channels, degree + 1, k)[:, :, 0].sum(1, keepdim=True)


def t0_share(w0: torch.Tensor, length: int, stride: int, padding: int) -> torch.Tensor:
    """(C_out, L_out): the convolution of a zero-padded constant-1 channel of ``length`` with ``w0`` (C_out, 1, k)."""
    ones = torch.ones(1, 1, length, dtype=w0.dtype, device=w0.device)
    return F.conv1d(ones, w0, stride=stride, padding=padding)[0]
