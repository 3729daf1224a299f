"""End to end: dataset -> run folder, the run folder contract, resume, eval, the example."""

import json
import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import TINY_MODEL

from ckanio import (
    ExperimentConfig,
    RunError,
    TrainConfig,
    WindowConfig,
    evaluate_run,
    run_experiment,
)
from ckanio.storage.run_folder import load_model, read_metrics, read_predictions

ROOT = Path(__file__).resolve().parents[1]


def test_run_folder_contract(tiny_run):
    files = {p.name for p in tiny_run.iterdir()}
    assert {"config.json", "checkpoint.pt", "checkpoint_last.pt", "predictions.h5", "metrics.csv",
            "metrics.json", "history.csv"} <= files
    assert not [f for f in files if f.endswith(".tmp")]
    config = json.loads((tiny_run / "config.json").read_text())
    assert config["model"]["name"] == "ckanio" and config["windows"]["window"] == 200
    assert set(config["data"]["split"]) == {"train", "val", "test"} and config["versions"]["torch"]
    ckpt = torch.load(tiny_run / "checkpoint.pt", weights_only=True)
    assert ckpt["model"] == "ckanio" and ckpt["model_args"]["channels"] == [8, 16, 16]
    preds = read_predictions(tiny_run)
    assert sorted(preds) == config["data"]["split"]["test"]
    for p in preds.values():
        assert p["p_gt"].shape == p["p_pred"].shape and p["p_gt"].shape[1] == 2
        assert p["v_gt"].shape == p["v_pred"].shape and len(p["t_window"]) == len(p["v_gt"])
        np.testing.assert_allclose(p["p_pred"][0], p["p_gt"][0])  # starts at the ground truth
    rows = read_metrics(tiny_run)
    assert [r["sequence"] for r in rows] == sorted(preds)
    summary = json.loads((tiny_run / "metrics.json").read_text())
    assert summary["mean"]["ate_m"] == pytest.approx(np.mean([r["ate_m"] for r in rows]))
    assert "zero_velocity" in summary["baselines"] and "RoNIN element-wise" in summary["conventions"]["ate_m"]


def _checksums(run):
    import hashlib
    return {str(p.relative_to(run)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(run.rglob("*"))
            if p.is_file() and p.relative_to(run).parts[0] not in ("evaluations", "export")}


def test_eval_reproduces_the_metrics_in_its_own_folder_and_changes_nothing_training_wrote(tiny_run, tiny_dataset,
                                                                                            tmp_path):
    import shutil
    before, sums = read_metrics(tiny_run), _checksums(tiny_run)
    s = evaluate_run(tiny_run, quiet=True, backend="torch")
    out = Path(s["written_to"])
    assert out == tiny_run / "evaluations" / "torch__test-split" and (out / "evaluation.json").is_file()
    for a, b in zip(before, read_metrics(out)):
        assert a["ate_m"] == pytest.approx(b["ate_m"], rel=1e-5)
    moved = tmp_path / "moved"                                                   # the same walks elsewhere: --data
    shutil.copytree(tiny_dataset, moved)
    other = Path(evaluate_run(tiny_run, quiet=True, backend="torch", data=f"ronin:{moved}")["written_to"])
    assert other.parent == out.parent and other.name.startswith("torch__moved-") and other != out
    again = evaluate_run(tiny_run, quiet=True, backend="torch")                  # the same evaluation: replaced
    assert Path(again["written_to"]) == out and not list(out.parent.glob(".tmp-*"))
    assert _checksums(tiny_run) == sums                                          # training's files, bit for bit


def _cfg(data, epochs):
    return ExperimentConfig(data=f"ronin:{data}", model_args=dict(TINY_MODEL), windows=WindowConfig(stride=40),
                            train=TrainConfig(epochs=epochs, lr=1e-3, batch_size=64, seed=3))


def test_resume_continues_a_killed_run(tiny_dataset, tmp_path):
    """Two epochs straight == one epoch, 'killed', then resumed for the second."""
    run_experiment(_cfg(tiny_dataset, 2), tmp_path / "straight", quiet=True)
    run_experiment(_cfg(tiny_dataset, 1), tmp_path / "killed", quiet=True)
    config = json.loads((tmp_path / "killed" / "config.json").read_text())
    config["train"]["epochs"] = 2  # the run was meant to have 2 epochs
    (tmp_path / "killed" / "config.json").write_text(json.dumps(config))
    run_experiment(_cfg(tiny_dataset, 2), tmp_path / "killed", resume=True, quiet=True)
    a = load_model(tmp_path / "straight", "checkpoint_last.pt").state_dict()
    b = load_model(tmp_path / "killed", "checkpoint_last.pt").state_dict()
    for k in a:
        torch.testing.assert_close(a[k], b[k], atol=1e-5, rtol=1e-4)
    with pytest.raises(RunError, match="already holds a run"):
        run_experiment(_cfg(tiny_dataset, 1), tmp_path / "killed", quiet=True)


def test_corrupt_run_files_give_one_clear_error(tiny_run, tmp_path):
    import shutil
    bad = tmp_path / "bad"
    shutil.copytree(tiny_run, bad)
    (bad / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(RunError, match="checkpoint.pt: corrupt checkpoint"):
        load_model(bad)
    (bad / "predictions.h5").write_bytes(b"\x00" * 10)
    with pytest.raises(RunError, match="predictions.h5"):
        read_predictions(bad)
    with pytest.raises(RunError, match="does not exist"):
        evaluate_run(tmp_path / "nope")


def test_quickstart_example_runs(tmp_path):
    mod = runpy.run_path(str(ROOT / "examples" / "00_quickstart.py"))
    summary = mod["main"](tmp_path / "qs", tiny=True)
    assert summary["n_sequences"] >= 1 and np.isfinite(summary["mean"]["ate_m"])


def test_import_ckanio_loads_no_viewer_stack():
    code = ("import sys, ckanio, ckanio.engine.execute, ckanio.models, ckanio.data.synthetic.generate, ckanio.study.matrix, "
            "ckanio.deploy.export, ckanio.engine.distributed; ckanio.models.list_models(); "
            "bad = [m for m in ('rerun', 'viser', 'plotly', 'workbench') if m in sys.modules]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.parametrize("model", ["ronin-tcn", "ronin-lstm"])
def test_ronin_sequence_protocol(tiny_dataset, tmp_path, model):
    """RoNIN's own LSTM/TCN training: 400/100 windows, per-frame targets, loss on cumulative
    positions; evaluated on the uniform windows through the mean of the per-frame outputs."""
    import json

    import torch

    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.storage.run_folder import load_model

    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model=model, windows=WindowConfig(stride=20),
                           train=TrainConfig(epochs=1, lr=1e-3, batch_size=32, windows_per_epoch=64, val_windows=32,
                                             protocol="sequence"))
    summary = run_experiment(cfg, tmp_path / "run", quiet=True)
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["model"]["args"]["readout"] == "mean" and config["train"]["protocol"] == "sequence"
    assert config["windows"]["window"] == 200 and summary["n_sequences"] == 2
    m = load_model(tmp_path / "run")
    x = torch.randn(2, 6, 200)
    with torch.no_grad():
        torch.testing.assert_close(m(x), m.forward_frames(x).mean(1))


def test_sequence_protocol_refuses_window_models(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, run_experiment
    from ckanio.utils.errors import CkanioError

    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", train=TrainConfig(epochs=1, protocol="sequence"))
    with pytest.raises(CkanioError, match=r"cannot train with protocol .sequence. \(it supports: window\)"):
        run_experiment(cfg, tmp_path / "run", quiet=True)
    assert not (tmp_path / "run").exists()


def test_compare_baselines_example_runs(tmp_path):
    mod = runpy.run_path(str(ROOT / "examples" / "01_compare_baselines.py"))
    md = mod["main"](tmp_path / "compare", tiny=True).read_text()
    assert "| IMUNet |" in md and "pocket (w/o gravity) ATE" in md and "RoNIN element-wise" in md


def test_the_same_seed_settings_and_data_give_identical_metrics(tiny_dataset, tmp_path):
    """Determinism: two runs of one request agree bit for bit (CPU, eager)."""
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.storage.run_folder import read_metrics, read_predictions

    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args={"channels": [4, 8, 8], "head_hidden": 8},
                           windows=WindowConfig(stride=40), train=TrainConfig(epochs=2, lr=1e-3, batch_size=32,
                                                                              windows_per_epoch=256, seed=3))
    a, b = (run_experiment(cfg, tmp_path / name, quiet=True) for name in ("a", "b"))
    assert a["mean"] == b["mean"]
    assert read_metrics(tmp_path / "a") == read_metrics(tmp_path / "b")
    pa, pb = read_predictions(tmp_path / "a"), read_predictions(tmp_path / "b")
    assert all(np.array_equal(pa[k]["v_pred"], pb[k]["v_pred"]) for k in pa)


def test_cosine_schedule_decays_to_a_hundredth_and_resumes_exactly(tiny_dataset, tmp_path, monkeypatch):
    """lr_schedule="cosine": the LR falls every step to lr/100 at the last one; a run killed after epoch 1
    and resumed ends with the same weights as one that ran straight through."""
    import dataclasses

    import ckanio.engine.trainer as train_mod
    cfg = _cfg(tiny_dataset, 3)
    cfg = dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, lr_schedule="cosine", patience=3))
    run_experiment(cfg, tmp_path / "straight", quiet=True)
    lrs = [float(r["lr"]) for r in __import__("csv").DictReader(open(tmp_path / "straight" / "history.csv"))]
    assert len(lrs) == 3 and lrs[0] > lrs[1] > lrs[2] and lrs[2] == pytest.approx(1e-5, rel=1e-6)

    real_log = train_mod.log
    def dying_log(msg, quiet=False):
        real_log(msg, quiet)
        if msg.startswith("epoch 1:"):
            raise KeyboardInterrupt("killed")
    monkeypatch.setattr(train_mod, "log", dying_log)
    with pytest.raises(KeyboardInterrupt):
        run_experiment(cfg, tmp_path / "killed", quiet=True)
    monkeypatch.setattr(train_mod, "log", real_log)
    run_experiment(cfg, tmp_path / "killed", resume=True, quiet=True)
    a = load_model(tmp_path / "straight", "checkpoint_last.pt").state_dict()
    b = load_model(tmp_path / "killed", "checkpoint_last.pt").state_dict()
    for k in a:
        torch.testing.assert_close(a[k], b[k], atol=1e-5, rtol=1e-4)


def test_eksa_kernel_variants_are_registered_models():
    from ckanio.models import create_model
    from ckanio.models.registry import model_info
    for kernel in ("essa", "taylor", "exact", "mean"):
        m = create_model(f"ckanio-{kernel}", **TINY_MODEL)
        assert m.cfg.eksa_kernel == kernel and model_info(f"ckanio-{kernel}").group == "extra"
        x = torch.randn(2, 6, 200)
        assert m(x).shape == (2, 2)
    with pytest.raises(ValueError, match="ckanio-essa has eksa_kernel 'essa'"):
        create_model("ckanio-essa", eksa_kernel="paper")


def test_compare_reads_a_named_evaluation_and_refuses_to_mix_int8_with_exact_backends(tiny_run, tmp_path):
    import shutil

    from ckanio.study.comparison import compare
    from ckanio.utils.errors import RunError, UsageError
    a, b = tmp_path / "a", tmp_path / "b"
    for copy in (a, b):  # without the evaluations other tests wrote into the shared run
        shutil.copytree(tiny_run, copy, ignore=shutil.ignore_patterns("evaluations"))
    cfg = json.loads((b / "config.json").read_text())
    cfg["seed"] = cfg["train"]["seed"] = 9                          # another seed of the same configuration
    (b / "config.json").write_text(json.dumps(cfg))
    evaluate_run(a, quiet=True, backend="torch")
    name = "torch__test-split"
    with pytest.raises(RunError, match=f"has no evaluation '{name}' \\(it has: none"):
        compare([a, b], evaluation=name)
    evaluate_run(b, quiet=True, backend="torch")
    assert all(r["n_seeds_method"] == 2 for r in compare([a, b], evaluation=name))
    summary = json.loads((b / "metrics.json").read_text())          # a run whose metrics an int8 eval overwrote
    (b / "metrics.json").write_text(json.dumps({**summary, "backend": "onnxruntime-int8"}))
    with pytest.raises(UsageError, match="onnxruntime-int8 \\(not exact\\).*refusing to mix backends"):
        compare([a, b])


def test_eval_never_deletes_a_folder_it_did_not_write(tiny_run, tmp_path):
    import shutil

    from ckanio.utils.errors import OutputError
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run, ignore=shutil.ignore_patterns("evaluations"))
    foreign = run / "evaluations" / ".tmp-torch__test-split"          # a user's folder where eval's temporary goes
    foreign.mkdir(parents=True)
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="carries no ckanio evaluation marker; nothing was deleted"):
        evaluate_run(run, quiet=True, backend="torch")
    assert (foreign / "notes.txt").read_text() == "mine" and not (run / "evaluations" / "torch__test-split").exists()
