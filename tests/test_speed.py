"""The fast paths give the same answers: ONNX Runtime against torch (<= 1e-4), the compiled model
against eager (slow tests), streaming against the batch path (<= 1e-4; exact against one window at a time), `workbench infer`
against `workbench eval`; and each refuses what it cannot do with one line, nothing written."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from ckanio.utils.errors import DataError, UsageError
from ckanio.utils.torch_compile import AUTO_MIN_STEPS, decide
from workbench.cli import main

pytest.importorskip("onnxruntime")


@pytest.fixture(scope="module")
def noeksa_run(tiny_dataset, tmp_path_factory) -> Path:
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    run = tmp_path_factory.mktemp("runs") / "noeksa"
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio-noeksa", model_args={"channels": [8, 16, 16],
                           "head_hidden": 32}, windows=WindowConfig(stride=20),
                           train=TrainConfig(epochs=1, lr=1e-3, batch_size=64, windows_per_epoch=256))
    run_experiment(cfg, run, quiet=True)
    return run


@pytest.mark.parametrize("which", ["tiny_run", "noeksa_run", "resnet_run"])
def test_onnx_export_matches_torch_in_onnxruntime(which, request, tmp_path):
    import onnxruntime as ort

    from ckanio.storage.run_folder import load_model
    run = tmp_path / "run"
    shutil.copytree(request.getfixturevalue(which), run, ignore=shutil.ignore_patterns("evaluations"))
    from tests.test_pipeline import _checksums
    sums = _checksums(run)
    assert main(["export", str(run), "--format", "onnx"]) == 0
    meta = json.loads((run / "export" / "model.onnx.json").read_text())
    assert meta["max_abs_difference_vs_torch"] <= 1e-4
    sess = ort.InferenceSession(str(run / "export" / "model.onnx"), providers=["CPUExecutionProvider"])
    model = load_model(run)
    for batch in (1, 33):  # the batch axis is dynamic
        x = torch.randn(batch, 6, 200, generator=torch.Generator().manual_seed(batch)) * 2 + 1
        got = sess.run(None, {"imu": x.numpy()})[0]
        with torch.no_grad():
            want = model(x).numpy()
        assert got.shape == want.shape and np.abs(got - want).max() <= 1e-4


def test_onnx_refuses_the_fused_kernel_with_one_line(tiny_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    ckpt = torch.load(run / "checkpoint.pt", weights_only=True)
    ckpt["model_args"]["chebyshev"] = "fused"
    torch.save(ckpt, run / "checkpoint.pt")
    assert main(["export", str(run), "--format", "onnx"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "uses chebyshev='fused'" in err[0] and "without an ONNX form" in err[0]
    assert not (run / "export").exists()


def test_infer_on_a_dataset_matches_eval_and_opens_in_the_viewer(tiny_run, tiny_dataset, tmp_path):
    from ckanio.storage.run_folder import read_metrics, read_predictions
    from workbench.viewer.data import ViewerData
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    for backend in ("torch", "onnxruntime"):
        if backend == "onnxruntime":
            assert main(["export", str(run), "--format", "onnx"]) == 0
        out = tmp_path / f"infer-{backend}"
        assert main(["infer", str(run), "--data", f"ronin:{tiny_dataset}", "--backend", backend, "--out", str(out),
                     "--quiet"]) == 0
        preds = read_predictions(out)
        assert len(preds) == 15  # every sequence of the dataset, not only the test split
        ref = read_predictions(run)
        for name, r in ref.items():  # the run's own test walks: the same velocities as its evaluation
            assert np.abs(preds[name]["v_pred"] - r["v_pred"]).max() <= 1e-4
        assert {m["sequence"] for m in read_metrics(out)} == set(preds)
        assert json.loads((out / "metrics.json").read_text())["backend"] == backend
        assert ViewerData([out]).labels == ["ckanio"]


def test_streaming_matches_the_batch_path_with_bounded_memory(tiny_run, tiny_dataset, tmp_path):
    from ckanio.data.dataset import load_dataset
    from ckanio.deploy.streaming import read_imu_csv, write_imu_csv
    from ckanio.storage.run_folder import read_predictions
    seq_name = next(iter(read_predictions(tiny_run)))
    seq = load_dataset(f"ronin:{tiny_dataset}", names=[seq_name])[0]
    csv = write_imu_csv(seq, tmp_path / "imu.csv")
    out = tmp_path / "traj.csv"
    assert main(["infer", str(tiny_run), "--stream", str(csv), "--out", str(out), "--backend", "torch", "--quiet"]) == 0
    got = np.loadtxt(out, delimiter=",", skiprows=1)
    ref = read_predictions(tiny_run)[seq_name]
    assert len(got) == len(ref["v_pred"])
    np.testing.assert_allclose(got[:, 0], ref["t_window"], atol=1e-6)
    # batches of 1024 and of 1 differ by float32 convolution order (measured 2.3e-5 m/s): 1e-4 against the
    # batch path; against single-window predictions the stream is exact (to the CSV's 6 decimals)
    np.testing.assert_allclose(got[:, 1:3], ref["v_pred"], atol=1e-4)
    from ckanio.data.windows import WindowConfig, WindowSet
    from ckanio.storage.run_folder import load_model
    ws = WindowSet([seq], WindowConfig(stride=20))
    x, _ = ws.gather(np.arange(len(ws)))
    from ckanio.deploy.fold import (
        inference_copy,  # what every backend runs (tests/test_fold.py: = the model)
    )
    model = inference_copy(load_model(tiny_run))
    with torch.no_grad():
        single = torch.cat([model(x[i:i + 1]) for i in range(len(x))]).numpy()
    np.testing.assert_allclose(got[:, 1:3], single, atol=1e-6)
    # positions: the batch path's trapezoid from the same start, here from 0
    p_ref = np.concatenate([[0, 0], np.cumsum(0.5 * (ref["v_pred"][1:] + ref["v_pred"][:-1])
                                              * np.diff(ref["t_window"])[:, None], axis=0).ravel()]).reshape(-1, 2)
    np.testing.assert_allclose(got[:, 3:5], p_ref, atol=1e-4)

    from ckanio.deploy.streaming import StreamingOdometry
    odo = StreamingOdometry(load_model(tiny_run), 200, 20)
    for sample in read_imu_csv(csv):
        odo.push(*sample)
    assert odo.ring.shape == (201, 6) and odo.times.shape == (200,)  # bounded: nothing grows per sample


def test_stream_bad_input_is_one_error(tiny_run, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,gx,gy,gz,ax,ay,az,qw,qx,qy\n0,0,0,0,0,0,9.8,1,0,0\n")
    assert main(["infer", str(tiny_run), "--stream", str(bad), "--out", str(tmp_path / "t.csv")]) == 2
    assert "lacks column(s) qz" in capsys.readouterr().err
    assert not (tmp_path / "t.csv").exists()
    bad.write_text("t,gx,gy,gz,ax,ay,az,qw,qx,qy,qz\n0,0,0,0,0,0,9.8,1,0,0,0\n0,0,0,0,0,0,9.8,1,0,0,0\n")
    from ckanio.deploy.streaming import read_imu_csv
    with pytest.raises(DataError, match="line 3: NaN/Inf or a time not after"):
        list(read_imu_csv(bad))
    assert main(["infer", str(tiny_run)]) == 2


def test_compile_policy(monkeypatch):
    assert decide("off", 10**6) == (False, "--compile off")
    assert decide("auto", AUTO_MIN_STEPS - 1)[0] is False
    assert decide("on", 1)[0] is True
    import ckanio.utils.torch_compile as c
    monkeypatch.setattr(c.shutil, "which", lambda name: None)
    use, why = decide("auto", 10**6)
    assert not use and "no C/C++ compiler" in why
    from ckanio.config.train import TrainConfig
    from ckanio.engine.plan import check_train
    from ckanio.models.registry import model_info
    with pytest.raises(UsageError, match="--compile on: no C/C\\+\\+ compiler"):
        check_train(TrainConfig(compile="on"), model_info("ckanio"))


def test_auto_backend_says_which_and_why(monkeypatch):
    from ckanio.deploy.backends import auto_backend
    assert auto_backend("torch", 10**6) == ("torch", "--backend torch")
    for n in (70, 10**6):  # one hour of IMU at batch 1024, and a thousand hours: eager channels-last is the fastest
        name, why = auto_backend("auto", n)
        assert name == "torch" and f"({n} batch(es)" in why and "repays compiling" in why
    with pytest.raises(UsageError, match="is not one of auto, torch"):
        auto_backend("tpu", 1)


def test_eager_backend_runs_a_big_batch_in_chunks_with_the_same_result(tiny_run):
    """The torch backend splits a batch into TORCH_CHUNK windows (fewer page faults): the same velocities, and the
    module sees no call above the chunk."""
    from ckanio.deploy.backends import TORCH_CHUNK, Backend
    from ckanio.storage.run_folder import load_model
    model = load_model(tiny_run)
    runner = Backend(model, "torch", batch_size=1024)
    seen = []
    runner.model.register_forward_pre_hook(lambda m, a: seen.append(len(a[0])))
    x = torch.randn(TORCH_CHUNK * 2 + 17, 6, 200, generator=torch.Generator().manual_seed(0))
    got = runner(x)
    assert seen == [TORCH_CHUNK, TORCH_CHUNK, 17]
    with torch.no_grad():
        want = runner.model(x)
    torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-5)


def test_history_records_the_compile_columns(tiny_run):
    import csv
    rows = list(csv.DictReader((tiny_run / "history.csv").open()))
    assert rows and all(r["compiled"] == "0" and float(r["compile_seconds"]) == 0 for r in rows)  # short run: eager


@pytest.mark.slow
def test_compiled_model_predicts_like_the_eager_one(tiny_run, tiny_dataset, tmp_path):
    """Inductor reorders float32 sums: predictions agree to 1e-4 m/s (measured ~1e-6)."""
    from ckanio.deploy.backends import Backend
    from ckanio.storage.run_folder import load_model
    model = load_model(tiny_run)
    x = torch.randn(50, 6, 200, generator=torch.Generator().manual_seed(0)) * 2
    with torch.no_grad():
        want = model(x)
    got = Backend(model, "compiled", batch_size=64)(x)
    assert (got - want).abs().max() <= 1e-4
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    own = (run / "metrics.json").read_bytes()
    before = json.loads(own)["mean"]["ate_m"]
    assert main(["eval", str(run), "--backend", "compiled", "--quiet"]) == 0
    after = json.loads((run / "evaluations" / "compiled__test-split" / "metrics.json").read_text())
    assert after["backend"] == "compiled" and after["mean"]["ate_m"] == pytest.approx(before, abs=1e-3)
    assert (run / "metrics.json").read_bytes() == own  # the run's own evaluation is untouched


@pytest.mark.slow
def test_compiled_training_runs_and_keeps_an_eager_checkpoint(tiny_dataset, tmp_path):
    import csv

    from ckanio.storage.run_folder import load_model
    out = tmp_path / "run"
    assert main(["train", "--data", f"ronin:{tiny_dataset}", "--out", str(out), "--compile", "on", "--epochs", "2",
                 "--lr", "1e-3", "--batch-size", "64", "--windows-per-epoch", "256", "--stride", "20", "--quiet",
                 "--model-args", "channels", "[8,16,16]", "head_hidden", "16"]) == 0
    rows = list(csv.DictReader((out / "history.csv").open()))
    assert rows[0]["compiled"] == "1" and float(rows[0]["compile_seconds"]) > 0
    sd = torch.load(out / "checkpoint.pt", weights_only=True)["state_dict"]
    assert not any(k.startswith("_orig_mod") for k in sd)  # the eager module's keys
    load_model(out)


@pytest.mark.parametrize("which", ["tiny_run", "resnet_run"])
def test_int8_backend_is_measured_by_its_ate_change(which, request, tmp_path):
    """int8 (static, calibrated on training windows) is not exact: the export records its largest output
    difference, and evaluation through it is scored like any backend; its ATE change against fp32 on the same
    walks is what the user reads (here it must stay a sane fraction; the demo's figure is in the README)."""
    from ckanio.engine.execute import evaluate_run
    run = tmp_path / "run"
    shutil.copytree(request.getfixturevalue(which), run, ignore=shutil.ignore_patterns("evaluations"))
    from tests.test_pipeline import _checksums
    sums = _checksums(run)
    assert main(["export", str(run), "--format", "onnx"]) == 0
    meta = json.loads((run / "export" / "model.onnx.json").read_text())
    assert (run / "export" / "model.int8.onnx").is_file() and meta["int8"]["max_abs_difference_vs_torch"] is not None
    fp32 = evaluate_run(run, quiet=True, backend="torch")["mean"]["ate_m"]
    int8 = evaluate_run(run, quiet=True, backend="onnxruntime-int8")["mean"]["ate_m"]
    assert np.isfinite(int8) and abs(int8 / fp32 - 1) < 0.5, (fp32, int8)
    assert evaluate_run(run, quiet=True, backend="onnxruntime")["mean"]["ate_m"] == pytest.approx(fp32, rel=1e-4)
    assert main(["eval", str(run), "--backend", "onnxruntime-int8", "--quiet"]) == 0
    assert sorted(p.name for p in (run / "evaluations").iterdir()) == [
        "onnxruntime-int8__test-split", "onnxruntime__test-split", "torch__test-split"]
    assert _checksums(run) == sums  # no evaluation changed what training wrote


def test_every_timing_benchmark_records_the_machine():
    """benchmarks/machine.py: the fp32 matmul peak and the thread count are measured in the same run and
    written beside every benchmark's figures (each timing script passes its result through ``stamp``)."""
    import importlib.util
    root = Path(__file__).resolve().parents[1] / "benchmarks"
    spec = importlib.util.spec_from_file_location("machine", root / "machine.py")
    machine = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(machine)
    m = machine.stamp({"figure": 1.0}, threads=1)["machine"]
    assert m["matmul_peak_gflops"] > 0.1 and m["threads"] == 1 and m["cpu_count"] >= 1 and len(m["date"]) == 16
    timing = ["analyze_speed", "attention_scaling", "compile_payoff", "design_choices", "eksa_gap", "inference",
              "infer_hour", "int8_accuracy", "kan_layout",
              "kan_inspect_speed", "learning_curves", "recording_speed", "run_all", "shared_prefix", "sim_to_real",
              "study_converged", "throughput", "viewer_speed"]
    for name in timing:
        assert "stamp(" in (root / f"{name}.py").read_text(), name


def test_int8_metadata_says_what_was_done_and_a_failure_never_blocks_fp32(tiny_run, tmp_path, monkeypatch, capsys):
    from ckanio.deploy import onnx_export
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    cfg = json.loads((run / "config.json").read_text())
    cfg["data"]["spec"] = cfg["data"]["resolved"] = f"ronin:{tmp_path / 'gone'}"  # the training walks are gone
    (run / "config.json").write_text(json.dumps(cfg))
    assert main(["export", str(run), "--format", "onnx"]) == 0
    meta = json.loads((run / "export" / "model.onnx.json").read_text())["int8"]
    assert meta["quantization"].startswith("dynamic") and meta["calibration_windows"] == 0
    assert "quantized dynamically" in capsys.readouterr().err

    def broken(*a, **k):
        raise RuntimeError("quantizer broke")
    monkeypatch.setattr(onnx_export, "int8_bytes", broken)
    assert main(["export", str(run), "--format", "onnx", "--out", str(tmp_path / "e2")]) == 0
    meta = json.loads((tmp_path / "e2" / "model.onnx.json").read_text())
    assert (tmp_path / "e2" / "model.onnx").is_file() and not (tmp_path / "e2" / "model.int8.onnx").exists()
    assert meta["int8"] == {"file": None, "quantization": "failed", "error": "RuntimeError: quantizer broke"}
    assert "int8 export failed (RuntimeError: quantizer broke)" in capsys.readouterr().err
