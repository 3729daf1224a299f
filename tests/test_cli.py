"""The workbench CLI as a user runs it: help, data synth, train/eval, and bad input that gives
one line, a non-zero exit, no traceback and nothing written."""

import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def wb(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "workbench.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


@pytest.mark.parametrize("cmd", [[], ["demo"], ["train"], ["eval"], ["data", "synth"], ["reproduce"], ["table"], ["export"],
                                 ["compare"], ["infer"], ["view"], ["record"]])
def test_help(cmd):
    r = wb(*cmd, "--help")
    assert r.returncode == 0 and "usage: workbench" in r.stdout


def test_synth_train_eval(tmp_path):
    r = wb("data", "synth", "--out", tmp_path / "d", "--n", 4, "--duration", 12, "--quiet")
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "d").glob("synth_*/data.hdf5"))) == 4
    run = tmp_path / "run"
    r = wb("train", "--data", f"synthetic:{tmp_path / 'd'}", "--epochs", 1, "--lr", 1e-3, "--batch-size", 64,
           "--stride", 40, "--model-args", "channels", "[8,16,16]", "head_hidden", "16", "--out", run)
    assert r.returncode == 0, r.stderr
    assert "epoch 1" in r.stderr  # progress is shown
    assert "ate_m" in r.stdout and "zero_velocity" in r.stdout
    r = wb("eval", run, "--quiet")
    assert r.returncode == 0 and "mean" in r.stdout


def corrupt_copy(src: Path, dst: Path, how: str) -> Path:
    shutil.copytree(src, dst)
    seq = sorted(p for p in dst.iterdir() if p.is_dir())[1]
    path = seq / "data.hdf5"
    with h5py.File(path, "r+") as f:
        if how == "missing_key":
            del f["synced/acce"]
        elif how == "nan":
            a = f["synced/acce"][()]; a[100, 0] = np.inf
            del f["synced/acce"]; f["synced/acce"] = a
        elif how == "non_monotonic":
            t = f["synced/time"][()]; t[500] = t[400]
            del f["synced/time"]; f["synced/time"] = t
        elif how == "short":
            for key in list(f["synced"]) :
                a = f["synced"][key][()][:150]; del f["synced"][key]; f["synced"][key] = a
            for key in list(f["pose"]):
                a = f["pose"][key][()][:150]; del f["pose"][key]; f["pose"][key] = a
    return path


@pytest.mark.parametrize("how, message", [("missing_key", "missing key 'synced/acce'"), ("nan", "NaN/Inf"),
                                          ("non_monotonic", "not strictly increasing"),
                                          ("short", "shorter than one window")])
def test_bad_data_one_line_nonzero_nothing_written(tiny_dataset, tmp_path, how, message):
    bad_file = corrupt_copy(tiny_dataset, tmp_path / "data", how)
    out = tmp_path / "run"
    r = wb("train", "--data", f"ronin:{tmp_path / 'data'}", "--epochs", 1, "--out", out, "--quiet")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert message in lines[0] and str(bad_file.parent.name) in lines[0]
    assert not out.exists()


def test_missing_folder_and_missing_run(tmp_path):
    r = wb("train", "--data", f"ronin:{tmp_path / 'nowhere'}", "--out", tmp_path / "run")
    assert r.returncode == 2 and r.stderr.startswith("error:") and "does not exist" in r.stderr
    assert not (tmp_path / "run").exists()
    r = wb("eval", tmp_path / "no-run")
    assert r.returncode == 2 and "run folder does not exist" in r.stderr and "Traceback" not in r.stderr
