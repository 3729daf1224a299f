"""Inference backends: one callable (B, 6, H*W) float32 tensor -> (B, D) velocity tensor, CPU out.

    torch        the eager module under no_grad, a batch run in chunks of ``TORCH_CHUNK`` windows
    compiled     torch.compile (inductor) of it; batches padded to one size, so one graph serves all
    onnxruntime  the run's model exported to ONNX (ckanio/deploy/onnx_export.py) in ONNX Runtime
    onnxruntime-int8  the same graph quantized to int8 (ckanio/deploy/quantize.py; export writes model.int8.onnx,
                 static, calibrated on training windows); not exact: its ATE change is measured, never a default
    auto         the fastest exact backend for the job, compile's warm-up counted (``auto_backend`` says which
                 and why): eager torch. Its inference copy runs channels-last (ckanio/deploy/channels_last.py),
                 which the compiled graph cannot: benchmarks/kan_layout.py, 2026-12-17, measured the compiled
                 backend at x0.98 (CKANIO) and x0.61 (RoNIN ResNet) of the torch backend's rate at batch 1024, so
                 compiling repays itself on no job (before the channels-last copy it gained x1.19 for CKANIO and
                 needed 240 batches to repay its 23 s compile). ONNX Runtime is slower than eager torch for both
                 (benchmarks/inference.py). ``--backend compiled`` still compiles.

Every backend runs the run's inference copy (``fold=True``, ckanio/deploy/fold.py): BatchNorm folded into the
layer before it, the KAN layers' T_0 channel turned into a bias and every convolution channels-last, exact up to
float rounding.

The torch backend also computes CKANIO's first stages once per walk instead of once per window
(``predict_windows``; ckanio/deploy/shared_prefix.py, exact): overlapping windows share them. ``share_prefix=False``
gives the per-window network (benchmarks/shared_prefix.py measures both on the same windows).

``precision="bf16"`` runs the torch backends under bfloat16 autocast (meant for CUDA; on a CPU
without bf16 matrix units it is slower); predictions come back as float32.

``TORCH_CHUNK``: eager inference runs in chunks of 256 windows. Larger batches allocate CKANIO's basis buffers (n
times a layer's input) above glibc's mmap threshold (32 MB at most), so every call maps fresh pages and faults them
in: at batch 1024 that halved CKANIO's rate (1,000 against 1,700-2,100 windows/s at 128-256, 2026-12-17). With the
channels-last convolutions of the inference copy (ckanio/deploy/channels_last.py) RoNIN ResNet runs within 10 % of
its whole-batch rate in chunks, faster in one run and slower in another (benchmarks/kan_layout.py), so one rule
serves every network.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import torch

from ckanio.deploy.fold import inference_copy, release_buffers
from ckanio.deploy.quantize import INT8_FILE
from ckanio.deploy.shared_prefix import plan_prefix, predict_shared
from ckanio.utils.errors import UsageError
from ckanio.utils.torch_compile import compile_module, compiler_missing

BACKENDS = ("auto", "torch", "compiled", "onnxruntime", "onnxruntime-int8")
TORCH_CHUNK = 256
PRECISIONS = ("fp32", "bf16")


def resolve_backend(name: str, n_batches: int) -> str:
    """The concrete backend for ``name`` (auto decided by the work size); raises on a bad name."""
    return auto_backend(name, n_batches)[0]


def auto_backend(name: str, n_batches: int) -> tuple[str, str]:
    """(concrete backend, why) for ``name`` and a job of ``n_batches`` batches of 1024 windows; raises on a bad
    name or a backend that cannot run here."""
    if name not in BACKENDS:
        raise UsageError(f"--backend {name!r} is not one of {', '.join(BACKENDS)}")
    if name == "compiled" and compiler_missing():
        raise UsageError(f"--backend compiled: {compiler_missing()}")
    if name.startswith("onnxruntime"):
        try:
            import onnxruntime  # noqa: F401
        except ImportError:
            raise UsageError(f"--backend {name} needs onnxruntime: pip install -e '.[onnx]'") from None
    if name != "auto":
        return name, f"--backend {name}"
    return "torch", (f"auto: eager torch, channels-last, CKANIO's first stages once per walk, infers at least as "
                     f"fast as compiled here, so no job ({n_batches} batch(es) of 1024 windows) repays compiling")


class Backend:
    """``backend(x)`` -> velocity; ``name`` says which one runs."""

    def __init__(self, model: torch.nn.Module, name: str, batch_size: int = 1024, device: torch.device | None = None,
                 onnx_path: Path | None = None, precision: str = "fp32", threads: int | None = None,
                 onnx_model: bytes | None = None, fold: bool = True, share_prefix: bool = True) -> None:
        if precision not in PRECISIONS:
            raise UsageError(f"precision {precision!r} is not one of {', '.join(PRECISIONS)}")
        self.name, self.batch_size, self.precision = name, batch_size, precision
        # the inference copy (ckanio/deploy/fold.py: BatchNorm folded, KAN T_0 as a bias): the same function, less work
        self.model = inference_copy(model) if fold else model.eval()
        self.device = device or next(model.parameters()).device
        self.fn = compile_module(self.model) if name == "compiled" else self.model
        self.chunk = TORCH_CHUNK if name == "torch" else None
        self.share_prefix = share_prefix and name == "torch" and precision == "fp32" and self.device.type == "cpu"
        self.session = None
        if name.startswith("onnxruntime"):
            from ckanio.deploy.onnx_export import onnx_session
            if name == "onnxruntime-int8" and onnx_path is not None:
                onnx_path = Path(onnx_path).with_name(INT8_FILE)
            if onnx_model is None and (onnx_path is None or not Path(onnx_path).is_file()):
                raise UsageError(f"--backend {name} needs the run's ONNX model: workbench export RUN --format onnx")
            self.session = onnx_session(onnx_model if onnx_model is not None else onnx_path, threads)
            self.input_name = self.session.get_inputs()[0].name

    def _autocast(self):
        if self.precision == "bf16":
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    @torch.no_grad()
    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        if self.session is not None:
            out = self.session.run(None, {self.input_name: np.ascontiguousarray(x.numpy(), np.float32)})[0]
            return torch.from_numpy(out)
        n = len(x)
        if self.name == "compiled" and n < self.batch_size:  # one static shape: pad, then drop the padding
            x = torch.cat([x, x[-1:].expand(self.batch_size - n, *x.shape[1:])])
        with self._autocast():
            if self.chunk and n > self.chunk:  # see TORCH_CHUNK: the same windows, fewer page faults
                out = torch.cat([self.fn(x[i:i + self.chunk].to(self.device)) for i in range(0, n, self.chunk)])
            else:
                out = self.fn(x.to(self.device))
        if self.name == "torch":
            release_buffers(self.model)
        return out[:n].float().cpu()

    def predict_windows(self, windows) -> torch.Tensor | None:
        """(M, D) velocities of every window of ``windows`` (a WindowSet), in window order, with the first stages
        computed once per walk (ckanio/deploy/shared_prefix.py); None where that does not apply (another backend or
        model, a window stride or start that does not line up), and the caller runs the windows one by one."""
        if not self.share_prefix:
            return None
        cfg = windows.cfg
        plan = plan_prefix(self.model, cfg.window, cfg.stride, cfg.history)
        if plan is None or len(windows) == 0:
            return None
        out = []
        for k in range(len(windows.names)):
            starts = windows.local_starts(k)
            if (starts % plan.stride).any():
                return None
            rows = slice(windows.offsets[k], windows.offsets[k + 1])
            if len(starts):
                out.append(predict_shared(self.model, windows.features[rows], starts, plan, cfg.window, TORCH_CHUNK))
        release_buffers(self.model)
        return torch.cat(out).float()
