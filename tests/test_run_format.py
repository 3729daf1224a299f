"""config.json is versioned: a run folder of format 1 (tests/fixtures/run_v1, written before
format_version existed) still opens in eval, record, view and export; unknown keys warn,
missing keys take the documented defaults, a newer format is refused with one line."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from ckanio.config.experiment import FORMAT_VERSION, ExperimentConfig, migrate
from ckanio.config.train import TrainConfig
from ckanio.data.synthetic.generate import SynthConfig, write_dataset
from ckanio.storage.run_folder import read_config
from ckanio.utils.errors import RunError
from workbench.cli import main

FIXTURE = Path(__file__).parent / "fixtures" / "run_v1"


@pytest.fixture()
def old_run(tmp_path) -> tuple[Path, Path]:
    """A copy of the format-1 run and the walks it was trained on, regenerated (same recipe)."""
    run = tmp_path / "run_v1"
    shutil.copytree(FIXTURE, run)
    data = write_dataset(tmp_path / "data", n_sequences=3, seed=7, cfg=SynthConfig.v1(duration_s=8.0))  # its walks: generator v1
    return run, data


def test_fixture_is_format_1():
    raw = json.loads((FIXTURE / "config.json").read_text())
    assert "format_version" not in raw and "synthetic" in raw["data"]


def test_migration_from_format_1():
    raw = json.loads((FIXTURE / "config.json").read_text())
    d = migrate(raw)
    assert d["format_version"] == FORMAT_VERSION and "synthetic" not in d["data"]
    cfg = ExperimentConfig.from_dict(d)
    assert cfg.model == "ckanio" and cfg.windows.stride == 50 and cfg.train.epochs == 1 and cfg.split_seed == 0


def test_unknown_keys_warn_and_missing_keys_take_defaults(capsys):
    d = migrate(json.loads((FIXTURE / "config.json").read_text()))
    d["train"]["warp_drive"] = True
    del d["train"]["patience"], d["windows"]["target_dim"]
    cfg = ExperimentConfig.from_dict(d, "RUN/config.json")
    assert "RUN/config.json: train: ignoring unknown setting(s) warp_drive" in capsys.readouterr().err
    assert cfg.train.patience == TrainConfig().patience and cfg.windows.target_dim == 2


def test_a_newer_format_is_refused(tmp_path):
    run = tmp_path / "r"
    shutil.copytree(FIXTURE, run)
    c = json.loads((run / "config.json").read_text())
    c["format_version"] = FORMAT_VERSION + 1
    (run / "config.json").write_text(json.dumps(c))
    with pytest.raises(RunError, match=f"format_version {FORMAT_VERSION + 1}; this ckanio reads formats 1..{FORMAT_VERSION}"):
        read_config(run)


def test_eval_record_view_export_open_a_format_1_run(old_run, capsys):
    run, data = old_run
    before = json.loads((run / "metrics.json").read_text())["mean"]["ate_m"]
    assert main(["eval", str(run), "--data", f"ronin:{data}", "--quiet"]) == 0
    (evaluation,) = (run / "evaluations").iterdir()                 # eval's own folder, named by backend and data
    after = json.loads((evaluation / "metrics.json").read_text())["mean"]["ate_m"]
    assert after == pytest.approx(before, rel=1e-5)  # the same walks, the same checkpoint, the same score
    assert main(["record", str(run), "--quiet"]) == 0
    assert (run / "recording.rrd").read_bytes()[:3] == b"RRF"
    assert main(["export", str(run)]) == 0
    assert sorted(p.name for p in (run / "export").iterdir() if p.suffix == ".tum") == ["synth_000_gt.tum",
                                                                                       "synth_000_pred.tum"]
    import viser

    from workbench.viewer.data import ViewerData
    from workbench.viewer.session import WorkbenchSession
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        session = WorkbenchSession(ViewerData([run]), server.gui, server.scene)
        assert session.data.labels == ["ckanio"] and list(session.data.sequences) == ["synth_000"]
        session.close()
    finally:
        server.stop()
