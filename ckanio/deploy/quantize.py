"""int8 through ONNX Runtime's quantization: the run's ONNX graph (the folded inference copy) with int8 weights.

    int8_bytes(onnx_bytes, calibration=None) -> bytes of an int8 model (same input and output)

Without ``calibration``: dynamic quantization (weights int8 once; activations quantized per batch at run time;
MatMul/Gemm and Conv become their integer forms). With ``calibration`` (a (N, 6, W) float32 array of training
windows): static QDQ quantization, the activation ranges fixed from those windows. Neither is exact: its effect
is measured as the change of ATE/RTE on test walks (benchmarks/inference.py on the demo's walks) and int8 is never
a default (``workbench infer --backend onnxruntime-int8`` asks for it).
"""

from __future__ import annotations

import contextlib
import io
import logging
import tempfile
from pathlib import Path

import numpy as np

from ckanio.utils.errors import UsageError

INT8_FILE = "model.int8.onnx"
"""Written beside model.onnx by ``workbench export --format onnx``."""


def int8_bytes(onnx_model: bytes, calibration: np.ndarray | None = None) -> bytes:
    try:
        from onnxruntime.quantization import (
            QuantType,
            quantize_dynamic,
            quantize_static,
        )
        from onnxruntime.quantization.calibrate import CalibrationDataReader
    except ImportError:
        raise UsageError("int8 needs onnxruntime's quantization: pip install -e '.[onnx]'") from None
    logging.getLogger("onnxruntime").setLevel(logging.ERROR)
    with tempfile.TemporaryDirectory(prefix="ckanio-int8-") as tmp, contextlib.redirect_stdout(io.StringIO()):
        src, dst = Path(tmp) / "model.onnx", Path(tmp) / "model.int8.onnx"
        src.write_bytes(onnx_model)
        if calibration is None:
            quantize_dynamic(str(src), str(dst), weight_type=QuantType.QInt8)
        else:
            class Reader(CalibrationDataReader):
                def __init__(self) -> None:
                    self.batches = iter(np.array_split(np.asarray(calibration, np.float32),
                                                       max(1, len(calibration) // 64)))

                def get_next(self):
                    b = next(self.batches, None)
                    return None if b is None else {"imu": b}

            quantize_static(str(src), str(dst), Reader(), weight_type=QuantType.QInt8,
                            activation_type=QuantType.QInt8)
        return dst.read_bytes()
