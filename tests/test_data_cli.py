"""`workbench data inspect` / `data convert`, and training from another layout (RIDI)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ckanio.data.dataset import load_dataset
from ckanio.data.synthetic.generate import SynthConfig, synthesize
from ckanio.data.synthetic.layouts import write_recording_ridi

ROOT = Path(__file__).resolve().parents[1]


def wb(*args):
    return subprocess.run([sys.executable, "-m", "workbench.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, timeout=300)


@pytest.fixture(scope="module")
def ridi_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("ridi")
    for i in range(5):
        write_recording_ridi(synthesize(50 + i, SynthConfig(duration_s=15.0)), root / f"walk_{i}")
    return root


def test_inspect_reports_every_sequence_and_flags_a_bad_one(ridi_root, tmp_path):
    r = wb("data", "inspect", f"ridi:{ridi_root}")
    assert r.returncode == 0, r.stderr
    for i in range(5):
        assert f"walk_{i}" in r.stdout
    assert "200.00" in r.stdout and r.stdout.count(" ok") == 5
    import shutil
    bad = tmp_path / "bad"
    shutil.copytree(ridi_root, bad)
    (bad / "walk_2" / "processed" / "data.csv").write_text("time,gyro_x\n1,2\n")
    r = wb("data", "inspect", str(bad))
    assert r.returncode == 0 and "error:" in r.stdout and "missing column" in r.stdout


def test_convert_round_trips_to_the_canonical_layout(ridi_root, tmp_path):
    r = wb("data", "convert", f"ridi:{ridi_root}", "--to", tmp_path / "canon", "--quiet")
    assert r.returncode == 0, r.stderr
    a, b = load_dataset(f"ridi:{ridi_root}"), load_dataset(f"ckanio:{tmp_path / 'canon'}")
    assert [s.name for s in a] == [s.name for s in b]
    for x, y in zip(a, b):
        for key in ("t", "gyro", "acc", "q_world_device", "p_world"):
            np.testing.assert_array_equal(getattr(x, key), getattr(y, key))


def test_train_from_a_ridi_dataset(ridi_root, tmp_path):
    r = wb("train", "--data", f"ridi:{ridi_root}", "--epochs", 1, "--lr", 1e-3, "--batch-size", 64, "--stride", 40,
           "--model-args", "channels", "[8,16,16]", "head_hidden", "16", "--out", tmp_path / "run", "--quiet")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "run" / "metrics.csv").is_file() and "ate_m" in r.stdout


def test_realism_compares_datasets_and_refuses_bad_input(tmp_path):
    import json

    from ckanio.data.synthetic.generate import write_dataset
    v1 = write_dataset(tmp_path / "v1", 3, 0, SynthConfig.v1(duration_s=30.0))
    v2 = write_dataset(tmp_path / "v2", 3, 0, SynthConfig(duration_s=30.0))
    out = tmp_path / "report"
    r = wb("data", "realism", f"synthetic:{v1}", f"synthetic:{v2}", "--label", "world 1", "world 2", "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    assert "world 1: 3 walks" in r.stdout and "Hz at 0.8 m/s" in r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == ["world 1", "world 2", "distances"] and summary["world 2"]["walks"] == 3
    assert summary["distances"]["reference"] == "world 1"             # both synthetic: the first is the reference
    assert summary["distances"]["world 2"]["lsd_acc_db"] > 0 == summary["distances"]["world 1"]["lsd_acc_db"]
    assert "| distance from world 1 | world 1 | world 2 |" in r.stdout
    assert summary["world 1"]["step_hz_median"] > summary["world 2"]["step_hz_median"]  # v1 stepped too fast
    figures = json.loads((out / "figures.json").read_text())
    assert set(figures) == {"cadence", "acc_spectrum", "gyro_spectrum", "placement", "turn", "speed", "standing"}
    assert all(fig["data"] for fig in figures.values())
    assert "<h1>Gait realism</h1>" in (out / "realism.html").read_text()
    # a dataset that is not there: one line, exit 2, nothing written
    bad = wb("data", "realism", f"synthetic:{v1}", f"ronin:{tmp_path / 'nope'}", "--out", tmp_path / "r2")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "nope" in bad.stderr
    assert not (tmp_path / "r2").exists()
    # a folder of the user's: never written into
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("x")
    mine = wb("data", "realism", f"synthetic:{v1}", "--out", tmp_path / "mine")
    assert mine.returncode == 2 and sorted(p.name for p in (tmp_path / "mine").iterdir()) == ["notes.txt"]
    labels = wb("data", "realism", f"synthetic:{v1}", f"synthetic:{v2}", "--label", "one", "--out", tmp_path / "r3")
    assert labels.returncode == 2 and "--label gives 1 names for 2 datasets" in labels.stderr
