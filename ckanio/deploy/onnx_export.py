"""ONNX export of a run's best model, for ONNX Runtime on phones and boards.

    export_onnx(run, out_dir) -> out_dir/model.onnx + out_dir/model.onnx.json

The graph takes ``imu`` (batch, 6, history * window) float32 — the world-frame [gyro rad/s,
acc m/s^2] window exactly as training saw it — and returns ``velocity`` (batch, D) m/s in the
world frame. The batch axis is dynamic; the input standardisation (CKANIO's training-set mean and
std, buffers of the model) is inside the graph, so a deployment feeds raw world-frame IMU.

Checked before anything is written: the run loads, the model has no part without an ONNX form
(the hand-written autograd kernel of ``chebyshev="fused"``), onnx/onnxscript are installed. After
export the file is run in ONNX Runtime against torch on a random batch and the largest
difference is recorded in model.onnx.json (the tests hold it to 1e-4).
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch

from ckanio.data.windows import input_channels
from ckanio.deploy.quantize import INT8_FILE, int8_bytes
from ckanio.storage.atomic import atomic_write_bytes
from ckanio.storage.run_folder import CHECKPOINT, load_model, read_config
from ckanio.utils.errors import UsageError

OPSET = 18


def unsupported_part(model: torch.nn.Module) -> str | None:
    """The first module that has no ONNX form, as words; None when every part exports."""
    for name, mod in model.named_modules():
        if getattr(mod, "method", None) == "fused":
            return (f"layer {name} uses chebyshev='fused' (a hand-written autograd kernel without an ONNX form); "
                    "retrain or rebuild with chebyshev 'trig' or 'recurrence', which compute the same values")
    return None


def check_exportable(run: Path) -> torch.nn.Module:
    for mod in ("onnx", "onnxscript"):
        try:
            __import__(mod)
        except ImportError:
            raise UsageError(f"ONNX export needs the {mod} package: pip install -e '.[onnx]'") from None
    model = load_model(run, CHECKPOINT)
    why = unsupported_part(model)
    if why:
        raise UsageError(f"{run}: cannot export to ONNX: {why}")
    return model


def walk_amplitude_meaning(windows: dict) -> str:
    """What the input's acc needs before the window where the run took the walker's amplitude out (config.json's
    windows; ckanio/data/walk_amplitude.py), "" where it did not."""
    horizon = windows.get("amplitude_horizon_s")
    if not horizon:
        return ""
    what = "bounce (vertical RMS)" if windows.get("amplitude_axes") == "vertical" else "amplitude"
    return (f"acc with the walker's own {what} over the last {horizon:g} s taken out "
            "(ckanio/data/walk_amplitude.py, before the window); ")


def export_onnx(run: Path, out_dir: Path) -> list[Path]:
    """Write model.onnx (+ .json) into ``out_dir``; returns the files written."""
    from ckanio.storage.ownership import check_output_dir, claim_dir

    run, out_dir = Path(run), Path(out_dir)
    check_output_dir(out_dir, "export")
    model = check_exportable(run).eval()
    cfg = read_config(run)
    window = cfg["windows"]["window"] * cfg["windows"].get("history", 1)
    channels = run_input_channels(cfg["windows"])
    from ckanio.deploy.fold import (
        inference_copy,  # the graph of the folded copy, checked against the original
    )
    data = onnx_bytes(inference_copy(model), window, f"{run}: ONNX export of {cfg['model']['name']}", channels)
    diff = max_difference(data, model, window, channels=channels)
    meta = {"model": cfg["model"]["name"], "model_args": cfg["model"]["args"], "opset": OPSET,
            "input": {"name": "imu", "shape": ["batch", channels, window], "dtype": "float32",
                      "meaning": "world-frame [gyro x,y,z rad/s, acc x,y,z m/s^2] of one window, time last; "
                                 + walk_amplitude_meaning(cfg["windows"])
                                 + ("then the device's y axis in the world frame; " if cfg["windows"].get("forward_axis")
                                    else "")
                                 + ("then the device's heading (geometry.device_heading); "
                                    if cfg["windows"].get("device_heading") else "")
                                 + "raw values: the input standardisation is inside the graph"},
            "output": {"name": "velocity", "shape": ["batch", cfg["windows"]["target_dim"]],
                       "meaning": "mean world-frame velocity of the window, m/s"},
            "max_abs_difference_vs_torch": diff}
    int8, meta["int8"] = int8_model(data, run, cfg, model, window)
    claim_dir(out_dir, "export")
    atomic_write_bytes(out_dir / "model.onnx", data)
    written = [out_dir / "model.onnx"]
    if int8 is not None:
        atomic_write_bytes(out_dir / INT8_FILE, int8)
        written.append(out_dir / INT8_FILE)
    atomic_write_bytes(out_dir / "model.onnx.json", (json.dumps(meta, indent=2) + "\n").encode())
    return [*written, out_dir / "model.onnx.json"]


def int8_model(data: bytes, run: Path, cfg: dict, model: torch.nn.Module, window: int) -> tuple[bytes | None, dict]:
    """(int8 bytes or None, the metadata that says what was done). Static QDQ from 512 training windows where the
    run's training walks are found, else dynamic quantization (said so); a quantization that fails is a warning
    line and no int8 file, never a failed fp32 export."""
    from ckanio.utils.errors import warn
    calibration = calibration_windows(run, cfg)
    if calibration is None:
        how = ("dynamic: int8 weights, activations quantized per batch at run time (the run's training walks were "
               "not found, so no activation ranges could be calibrated)")
        warn(run, "int8 export: the training walks are not found; model.int8.onnx is quantized dynamically")
    else:
        how = f"static QDQ, int8 weights and activations, ranges from {len(calibration)} training windows"
    try:
        int8 = int8_bytes(data, calibration)
        diff = max_difference(int8, model, window, channels=run_input_channels(cfg["windows"]))
    except Exception as e:  # ONNX Runtime's quantizer raises many kinds; the fp32 export stands
        why = f"{e.__class__.__name__}: {str(e).splitlines()[0][:160] if str(e) else ''}"
        warn(run, f"int8 export failed ({why}); model.onnx is written without model.int8.onnx")
        return None, {"file": None, "quantization": "failed", "error": why}
    return int8, {"file": INT8_FILE, "quantization": how + " (ckanio/deploy/quantize.py); not exact: measure its "
                  "ATE change (workbench eval RUN --backend onnxruntime-int8)", "calibration_windows":
                  0 if calibration is None else int(len(calibration)), "max_abs_difference_vs_torch": diff}


def calibration_windows(run: Path, cfg: dict, n: int = 512) -> np.ndarray | None:
    """``n`` evenly spaced training windows of the run (raw input, (n, 6, H W)); None when its data is gone."""
    from ckanio.config.experiment import ExperimentConfig
    from ckanio.data.dataset import DataSpec, load_dataset
    from ckanio.data.windows import WindowSet
    from ckanio.storage.run_folder import run_data
    from ckanio.utils.arrays import evenly_spaced
    from ckanio.utils.errors import CkanioError
    try:
        exp = ExperimentConfig.from_dict(cfg)
        seqs = load_dataset(DataSpec.parse(run_data(run, cfg)), names=cfg["data"]["split"]["train"],
                            rate_hz=exp.windows.rate_hz)
    except (CkanioError, OSError, KeyError):
        return None
    ws = WindowSet(seqs, exp.windows)
    x, _ = ws.gather(evenly_spaced(len(ws), n))
    return x.numpy()


def run_input_channels(windows: dict) -> int:
    """The model input's channels from a run's config.json ``windows`` (ckanio/data/windows.py ``input_channels``)."""
    return input_channels(windows.get("forward_axis", False), windows.get("device_heading", False))


def onnx_bytes(model: torch.nn.Module, window: int, what: str = "ONNX export", channels: int = 6) -> bytes:
    """The ONNX file of ``model`` for inputs (batch, channels, window), batch dynamic; UsageError on failure."""
    x = torch.randn(4, channels, window)
    with tempfile.TemporaryDirectory(prefix="ckanio-onnx-") as tmp:
        path = Path(tmp) / "model.onnx"
        try:
            with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):  # the exporter's chatter
                warnings.simplefilter("ignore")
                logging.getLogger("torch.onnx").setLevel(logging.ERROR)
                program = torch.onnx.export(model.eval(), (x,), input_names=["imu"], output_names=["velocity"],
                                            verbose=False, dynamic_shapes={"x": {0: torch.export.Dim("batch")}},
                                            opset_version=OPSET, dynamo=True, external_data=False, optimize=True)
                program.save(str(path), external_data=False)
        except Exception as e:  # the exporter raises many kinds; one line names the model and the cause
            raise UsageError(f"{what} failed: {e.__class__.__name__}: {str(e).splitlines()[0][:200]}") from None
        return path.read_bytes()


def max_difference(onnx_bytes: bytes, model: torch.nn.Module, window: int, batch: int = 7,
                   channels: int = 6) -> float | None:
    """Largest |onnxruntime - torch| on a random batch (a batch size the export never saw);
    None when onnxruntime is not installed."""
    try:
        import onnxruntime as ort
    except ImportError:
        return None
    sess = ort.InferenceSession(onnx_bytes, providers=["CPUExecutionProvider"])
    x = torch.randn(batch, channels, window, generator=torch.Generator().manual_seed(0)) * 3
    with torch.no_grad():
        want = model(x).numpy()
    got = sess.run(None, {sess.get_inputs()[0].name: x.numpy()})[0]
    return float(np.abs(got - want).max())


def onnx_session(path_or_bytes, threads: int | None = None):
    """An ONNX Runtime session on the CPU (``threads`` intra-op threads; None: its default)."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    if threads:
        opts.intra_op_num_threads = threads
    opts.log_severity_level = 3
    src = path_or_bytes if isinstance(path_or_bytes, bytes) else os.fspath(path_or_bytes)
    return ort.InferenceSession(src, sess_options=opts, providers=["CPUExecutionProvider"])
