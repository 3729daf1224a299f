"""Trust: nothing a user owns is touched, every check runs before the first write.

Each case hashes every file under tmp_path before and after the command and asserts the tree is
byte-for-byte identical, the exit code is 2 and stderr is one line without a traceback."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pytest

from ckanio.data.synthetic.generate import SynthConfig, write_dataset
from ckanio.storage.ownership import MARKER, check_output_dir, claim_dir, remove_owned
from ckanio.utils.errors import OutputError
from workbench.cli import main

TINY = ["--model-args", "channels", "[4,4,4]", "head_hidden", "4", "--epochs", "1", "--batch-size", "16",
        "--stride", "50", "--quiet"]


def tree(root: Path) -> dict[str, str]:
    """Relative path -> sha256 of every file (and '<dir>' for every folder) under root."""
    out = {}
    for p in sorted(Path(root).rglob("*")):
        out[str(p.relative_to(root))] = "<dir>" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def refused(capsys, argv: list[str], root: Path, expect: str) -> str:
    """Run the CLI in-process; assert exit 2, one error line containing ``expect``, no change under root."""
    before = tree(root)
    capsys.readouterr()
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    assert expect in lines[0], lines[0]
    assert tree(root) == before, "the command changed files"
    return lines[0]


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("small") / "walks", 3, seed=7, cfg=SynthConfig(duration_s=8.0))


@pytest.fixture()
def ws(tmp_path, small) -> Path:
    """A workspace: the user's notes folder, a RoNIN-layout dataset of theirs, a 2-walk dataset."""
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("my own notes\n")
    shutil.copytree(small, tmp_path / "ronin")
    (tmp_path / "ronin" / "synthetic.json").unlink()
    (tmp_path / "ronin" / MARKER).unlink()
    shutil.copytree(small, tmp_path / "two")
    shutil.rmtree(tmp_path / "two" / "synth_002")
    return tmp_path


def test_synthetic_spec_on_a_users_folder_touches_nothing(capsys, ws):
    refused(capsys, ["train", "--data", f"synthetic:{ws / 'mine'}", "--out", ws / "run", *TINY], ws, "no synthetic.json")
    refused(capsys, ["train", "--data", f"synthetic:{ws / 'ronin'}", "--out", ws / "run", *TINY], ws,
            "not a synthetic dataset")
    refused(capsys, ["data", "synth", "--out", ws / "mine", "--n", 3, "--quiet"], ws, "was not created by ckanio")
    refused(capsys, ["data", "synth", "--out", ws / "ronin", "--n", 3, "--quiet"], ws, "was not created by ckanio")


def test_a_synthetic_dataset_is_never_silently_replaced(capsys, tmp_path):
    assert main(["data", "synth", "--out", str(tmp_path / "d"), "--n", "4", "--duration", "8", "--quiet"]) == 0
    line = refused(capsys, ["data", "synth", "--out", tmp_path / "d", "--n", 5, "--duration", 8, "--quiet"], tmp_path,
                   "synthetic.json: holds a synthetic dataset with other settings")
    assert "n_sequences: 4 there, 5 requested" in line
    assert main(["data", "synth", "--out", str(tmp_path / "d"), "--n", "4", "--duration", "8", "--quiet"]) == 0
    assert "nothing written" in capsys.readouterr().out  # the identical request reuses it


BAD = [  # (id, argv builder, expected text)
    ("unknown-model", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--model", "nope", "--out", w / "r"],
     "unknown model nope; registered: ronin-resnet"),
    ("loss-not-supported", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--loss", "nll", "--out", w / "r", *TINY],
     "model ckanio cannot train with loss 'nll' (it supports: mse; ckanio-sigma has a sigma output)"),
    ("protocol-not-supported", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--protocol", "sequence",
                                          "--out", w / "r", *TINY], "cannot train with protocol 'sequence'"),
    ("two-sequences", lambda w: ["train", "--data", f"synthetic:{w / 'two'}", "--out", w / "r", *TINY],
     "2 sequence(s); the 8:1:1 train/val/test split needs at least 3"),
    ("missing-path", lambda w: ["train", "--data", f"ronin:{w / 'nowhere'}", "--out", w / "r", *TINY],
     "dataset folder does not exist"),
    ("wrong-layout", lambda w: ["train", "--data", f"tlio:{w / 'ronin'}", "--out", w / "r", *TINY],
     "no sequence folders in the tlio layout"),
    ("unknown-kind", lambda w: ["train", "--data", f"kitti:{w / 'ronin'}", "--out", w / "r", *TINY],
     "unknown dataset kind 'kitti'"),
    ("bad-model-arg", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--out", w / "r", *TINY,
                                 "--model-args", "wings", "3"], "does not accept --model-args"),
    ("bad-device", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--device", "tpu", "--out", w / "r", *TINY],
     "--device 'tpu' is not one of auto, cpu, cuda"),
    ("negative-epochs", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--out", w / "r", *TINY, "--epochs", "-1"],
     "--epochs must be a positive integer, got -1"),
    ("epochs-not-a-number", lambda w: ["train", "--epochs", "many", "--out", w / "r"], "Error parsing --epochs"),
    ("unknown-option", lambda w: ["train", "--bogus", "3"], "Unrecognized options: --bogus"),
    ("unknown-preset", lambda w: ["train", "--preset", "fast"], "unknown --preset 'fast'"),
    ("zero-stride", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--out", w / "r", *TINY, "--stride", "0"],
     "--stride must be a positive integer"),
    ("resume-without-out", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--resume", *TINY],
     "--resume needs --out RUN"),
    ("resume-nothing", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--out", w / "mine", "--resume", *TINY],
     "has no run to resume"),
    ("out-is-users-folder", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--out", w / "mine", *TINY],
     "was not created by ckanio"),
    ("out-is-a-file", lambda w: ["train", "--data", f"ronin:{w / 'ronin'}", "--out", w / "mine" / "notes.txt", *TINY],
     "exists and is not a folder"),
    ("demo-on-real-data", lambda w: ["demo", "--data", f"ronin:{w / 'ronin'}", "--no-view", "--out", w / "r"],
     "is not synthetic:PATH"),
    ("reproduce-unknown-method", lambda w: ["reproduce", "--out", w / "m", "--methods", "nope"], "unknown method(s) nope"),
    ("reproduce-loss", lambda w: ["reproduce", "--out", w / "m", "--data", f"ronin:{w / 'ronin'}", "--methods", "ckanio",
                                  "--loss", "nll"], "cannot train with loss 'nll'"),
    ("reproduce-into-users-folder", lambda w: ["reproduce", "--out", w / "mine", "--data", f"ronin:{w / 'ronin'}",
                                               "--methods", "ckanio"], "was not created by ckanio"),
    ("eval-missing-run", lambda w: ["eval", w / "no-run"], "run folder does not exist"),
    ("record-over-users-file", lambda w: ["record", w / "no-run", "--out", w / "mine" / "notes.txt"], "must end in .rrd"),
    ("export-into-users-folder", lambda w: ["export", w / "no-run", "--out", w / "mine"], "was not created by ckanio"),
    ("convert-into-users-folder", lambda w: ["data", "convert", f"ronin:{w / 'ronin'}", "--to", w / "mine"],
     "was not created by ckanio"),
    ("view-rerun-two", lambda w: ["view", w / "a", w / "b", "--rerun"], "--rerun/--native take one run"),
]


@pytest.mark.parametrize("case, argv, expect", BAD, ids=[b[0] for b in BAD])
def test_bad_invocations_exit_2_with_one_line_and_change_nothing(capsys, ws, case, argv, expect):
    refused(capsys, argv(ws), ws, expect)
    assert not (ws / "r").exists() and not (ws / "m").exists()


def test_existing_run_and_resume_with_other_settings(capsys, ws):
    args = ["train", "--data", f"ronin:{ws / 'ronin'}", "--out", str(ws / "run"), *TINY]
    assert main(args) == 0
    refused(capsys, args, ws, "already holds a run; pass --resume")
    line = refused(capsys, [*args, "--resume", "--epochs", "2", "--lr", "0.5"], ws, "--resume with other settings")
    assert "train.epochs: 1 in the run, 2 requested" in line and "train.lr" in line
    assert main([*args, "--resume"]) == 0  # the same settings resume (nothing left to train)


def test_split_seed_is_apart_from_the_training_seed(tiny_dataset):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig
    from ckanio.engine.plan import resolve
    from workbench.cli import parse

    assert parse("train", ["--seed", "3"]).experiment.split_seed == 0
    plans = [resolve(ExperimentConfig(data=f"ronin:{tiny_dataset}", model_args={"channels": [4, 4, 4], "head_hidden": 4},
                                      windows=WindowConfig(stride=50), train=TrainConfig(seed=s)), Path("/nonexistent"))
             for s in (0, 1)]
    assert plans[0].split == plans[1].split  # the same test walks for both training seeds
    other = resolve(ExperimentConfig(data=f"ronin:{tiny_dataset}", model_args={"channels": [4, 4, 4], "head_hidden": 4},
                                     windows=WindowConfig(stride=50), split_seed=5), Path("/nonexistent"))
    assert other.split["test"] != plans[0].split["test"]


def test_config_json_records_format_and_both_seeds(tiny_run):
    import json

    from ckanio.config.experiment import FORMAT_VERSION
    c = json.loads((tiny_run / "config.json").read_text())
    assert c["format_version"] == FORMAT_VERSION and c["data"]["split_seed"] == 0 and c["seed"] == 0
    assert (tiny_run / MARKER).is_file()


def test_ownership_rules(tmp_path):
    (tmp_path / "user").mkdir()
    (tmp_path / "user" / "a.txt").write_text("x")
    with pytest.raises(OutputError, match="not created by ckanio"):
        check_output_dir(tmp_path / "user", "export")
    with pytest.raises(OutputError, match="no ckanio run marker"):
        remove_owned(tmp_path / "user", "run")
    assert (tmp_path / "user" / "a.txt").read_text() == "x"
    d = claim_dir(tmp_path / "new" / "out", "export")
    (d / "f.tum").write_text("1")
    check_output_dir(d, "export")  # ours, same kind: fine
    with pytest.raises(OutputError, match="is a ckanio export folder, not a run folder"):
        check_output_dir(d, "run")
    remove_owned(d, "export")
    assert not d.exists()


def test_checkpoints_are_fsynced_and_atomic(tmp_path, monkeypatch):
    import os

    import torch

    from ckanio.storage.atomic import atomic_torch_save
    synced = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(fd), real(fd)))
    atomic_torch_save(tmp_path / "c.pt", {"w": torch.ones(3)})
    assert synced and sorted(p.name for p in tmp_path.iterdir()) == ["c.pt"]
    assert torch.load(tmp_path / "c.pt", weights_only=True)["w"].sum() == 3
