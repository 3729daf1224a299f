"""The experiment matrix: cells, gravity-ablation columns, resumption (a killed `workbench
reproduce` picks up where it stopped), parallel workers, and the table it renders."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ckanio.config.train import TrainConfig
from ckanio.data.synthetic.generate import SynthConfig, write_dataset
from ckanio.data.windows import WindowConfig
from ckanio.storage.run_folder import CHECKPOINT_INIT, CONFIG, METRICS_JSON
from ckanio.study.matrix import (
    MatrixConfig,
    SyntheticDataset,
    cell_dir,
    cell_state,
    cells,
    data_columns,
    run_cell,
    run_matrix,
    synthetic_columns,
)
from ckanio.utils.errors import RunError
from polling import wait_for

ROOT = Path(__file__).resolve().parents[1]
FAST = dict(epochs=1, windows_per_epoch=64, batch_size=32, lr=1e-3, val_windows=32)


@pytest.fixture(scope="module")
def second_dataset(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("data2") / "walks"
    return write_dataset(root, n_sequences=5, seed=7, cfg=SynthConfig(duration_s=15.0))


def test_columns_and_cells(tmp_path, tiny_dataset, second_dataset):
    cols = data_columns([f"ronin:{tiny_dataset}", f"ronin:{second_dataset}"], gravity_of="walks")
    assert [c.name for c in cols] == ["tiny", "walks", "walks (w/o gravity)"]
    assert cols[2].remove_gravity and cols[2].base == "walks" and cols[2].data == cols[1].data
    cfg = MatrixConfig(cols, methods=["ckanio", "ckanio-noeksa", "ronin-lstm"])
    pairs = [(c.name, m) for c, m in cells(cfg)]
    assert len(pairs) == 3 + 3 + 2 and ("walks (w/o gravity)", "ckanio-noeksa") not in pairs  # no ablation there
    assert pairs[0][1] == "ronin-lstm"  # the slowest method first
    syn = synthetic_columns(tmp_path)
    assert len(syn) == 4 and syn[-1].name == "synth-mixed (w/o gravity)" and syn[0].data.startswith("ronin:")
    with pytest.raises(Exception, match="not one of the columns"):
        data_columns([f"ronin:{tiny_dataset}"], gravity_of="nope")


def test_synthetic_benchmark_columns_differ(tmp_path):
    from ckanio.data.dataset import load_dataset
    small = [SyntheticDataset("a", "", 3, 10.0, 1, {"placements": ["handheld"], "motion": {"speed_max_m_s": 0.8}}),
             SyntheticDataset("b", "", 3, 12.0, 2, {"noise": {"acc_noise_m_s2": 0.5}})]
    cfg = MatrixConfig(synthetic_columns(tmp_path, small, gravity_of=None), synthetic=small)
    from ckanio.study.matrix import prepare
    prepare(cfg, tmp_path, quiet=True)
    a, b = load_dataset(cfg.columns[0].data), load_dataset(cfg.columns[1].data)
    assert len(a) == len(b) == 3 and a[0].duration_s == pytest.approx(10.0, abs=0.1) and b[0].duration_s == pytest.approx(12.0, abs=0.1)
    info = json.loads(next((tmp_path / "_data" / "a").glob("*/info.json")).read_text())
    assert {p["placement"] for p in info["synthetic"]["placements"]} == {"handheld"}
    # a rerun with other settings is refused instead of mixing two matrices in one folder
    with pytest.raises(Exception, match="other settings"):
        prepare(MatrixConfig(cfg.columns, methods=["ckanio"], synthetic=small), tmp_path, quiet=True)


def test_matrix_runs_resumes_a_partial_cell_and_restarts_a_stale_one(tmp_path, tiny_dataset):
    cfg = MatrixConfig(data_columns([f"ronin:{tiny_dataset}"], gravity_of="tiny"), methods=["ckanio-noeksa", "tlio"],
                       train=TrainConfig(**FAST), windows=WindowConfig(stride=20))
    timing = run_matrix(cfg, tmp_path, jobs=2, quiet=True)  # two worker processes
    assert timing["ran"] == 3 and timing["skipped"] == 0
    logs = sorted(p.name for p in (tmp_path / "_logs").iterdir())  # the workers' progress
    assert logs == ["tiny__ckanio-noeksa.log", "tiny__tlio.log", "tiny_wo_gravity__tlio.log"]
    assert "epoch 1" in (tmp_path / "_logs" / "tiny__tlio.log").read_text()
    d = {m: cell_dir(tmp_path, cfg.columns[0], m) for m in cfg.methods}
    assert all(cell_state(p) == "done" for p in d.values())
    g = cell_dir(tmp_path, cfg.columns[1], "tlio")
    assert json.loads((g / CONFIG).read_text())["windows"]["remove_gravity"] is True
    # a cell killed after its last epoch (config + checkpoints, no metrics) resumes, not restarts
    init_mtime = (d["tlio"] / CHECKPOINT_INIT).stat().st_mtime_ns
    (d["tlio"] / METRICS_JSON).unlink()
    assert cell_state(d["tlio"]) == "partial"
    # a cell folder that died before writing its config starts again (its run marker proves it is ours)
    stale = d["ckanio-noeksa"]
    for f in stale.iterdir():
        if f.name != ".ckanio":
            f.unlink()
    (stale / "checkpoint_init.pt.tmp").write_bytes(b"half")
    assert cell_state(stale) == "stale"
    done_mtime = (g / METRICS_JSON).stat().st_mtime_ns
    # ... but without the marker it is somebody else's: refused, untouched, nothing written
    (stale / ".ckanio").rename(tmp_path / "marker")
    with pytest.raises(RunError, match="did not write"):
        run_matrix(cfg, tmp_path, jobs=1, quiet=True)
    assert sorted(p.name for p in stale.iterdir()) == ["checkpoint_init.pt.tmp"]
    assert cell_state(d["tlio"]) == "partial"
    (tmp_path / "marker").rename(stale / ".ckanio")
    timing = run_matrix(cfg, tmp_path, jobs=1, quiet=True)
    assert timing["ran"] == 2 and timing["skipped"] == 1
    assert (d["tlio"] / CHECKPOINT_INIT).stat().st_mtime_ns == init_mtime          # resumed
    assert (d["tlio"] / METRICS_JSON).is_file() and not (stale / "checkpoint_init.pt.tmp").exists()
    assert (g / METRICS_JSON).stat().st_mtime_ns == done_mtime                     # skipped
    runs = json.loads((tmp_path / "timing.json").read_text())["invocations"]
    assert [r["ran"] for r in runs] == [3, 2]


def test_nll_override_reaches_the_cell(tmp_path, tiny_dataset):
    cfg = MatrixConfig(data_columns([f"ronin:{tiny_dataset}"]), methods=["tlio"], train=TrainConfig(**FAST),
                       windows=WindowConfig(stride=20), method_train={"tlio": {"loss": "nll"}})
    from ckanio.study.matrix import prepare
    prepare(cfg, tmp_path, quiet=True)
    s = run_cell(json.loads(json.dumps(cfg.to_dict())), "tiny", "tlio", str(tmp_path))
    config = json.loads((cell_dir(tmp_path, cfg.columns[0], "tlio") / CONFIG).read_text())
    assert config["train"]["loss"] == "nll" and s["n_sequences"] == 2


def test_matrix_model_args_reach_every_cell_and_name_the_method(tmp_path, tiny_dataset):
    """--model-args of a matrix (e.g. every model in the learned canonical frame) are every cell's model arguments,
    survive the manifest, and name the method against a matrix without them."""
    from ckanio.study.identity import differing, matrix_settings
    from ckanio.study.matrix import prepare
    cfg = MatrixConfig(data_columns([f"ronin:{tiny_dataset}"]), methods=["ronin-resnet"], train=TrainConfig(**FAST),
                       windows=WindowConfig(stride=20), model_args={"frame": "canonical", "frame_hidden": 8})
    d = json.loads(json.dumps(cfg.to_dict()))
    assert MatrixConfig.from_dict(d).model_args == {"frame": "canonical", "frame_hidden": 8}
    prepare(cfg, tmp_path, quiet=True)
    run_cell(d, "tiny", "ronin-resnet", str(tmp_path))
    config = json.loads((cell_dir(tmp_path, cfg.columns[0], "ronin-resnet") / CONFIG).read_text())
    assert config["model"]["args"]["frame"] == "canonical" and config["model"]["args"]["frame_hidden"] == 8
    plain = json.loads(json.dumps(MatrixConfig(cfg.columns, methods=["ronin-resnet"], train=cfg.train,
                                               windows=cfg.windows).to_dict()))
    assert differing([matrix_settings(plain), matrix_settings(d)]) == ["frame", "frame_hidden"]


def test_killed_reproduce_resumes_from_the_cli(tmp_path, tiny_dataset, second_dataset):
    out = tmp_path / "m"
    args = [sys.executable, "-m", "workbench", "reproduce", "--out", str(out), "--data", f"ronin:{tiny_dataset}",
            "--data", f"ronin:{second_dataset}", "--methods", "ckanio-noeksa,ronin-resnet", "--epochs", "1",
            "--windows-per-epoch", "64", "--batch-size", "32", "--lr", "1e-3", "--val-windows", "32", "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not list(out.glob("*/*/metrics.json")):
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    first = list(out.glob("*/*/metrics.json"))
    assert 1 <= len(first) < 4, "kill the matrix while cells are left"
    mtimes = {p: p.stat().st_mtime_ns for p in first}
    r = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert len(list(out.glob("*/*/metrics.json"))) == 4
    assert all(p.stat().st_mtime_ns == t for p, t in mtimes.items())  # finished cells were not rerun
    assert f"{len(first)} already done" in r.stdout and "| RoNIN ResNet |" in r.stdout
    assert (out / "table" / "table1.md").is_file()


def test_bad_input_is_one_line_and_writes_nothing(tmp_path, tiny_dataset):
    import pickle

    from ckanio.utils.errors import DataError
    e = pickle.loads(pickle.dumps(DataError("/x/data.hdf5", "missing key 'synced/time'")))  # crosses processes
    assert str(e) == "/x/data.hdf5: missing key 'synced/time'" and e.path == "/x/data.hdf5"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for extra in (["--data", f"ronin:{tmp_path / 'nowhere'}"], ["--data", f"ridi:{tiny_dataset}"],
                  ["--data", f"ronin:{tiny_dataset}", "--methods", "ckanio,nope"]):
        r = subprocess.run([sys.executable, "-m", "workbench", "reproduce", "--out", str(tmp_path / "m"), *extra],
                           cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
        assert r.returncode != 0 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not (tmp_path / "m").exists()


def test_benchmark_v2_has_ten_test_walks_per_column_and_an_unseen_column():
    from ckanio.data.windows import split_sequences
    from ckanio.study.matrix import SYNTHETIC_BENCHMARK_V2
    mixed, unseen = SYNTHETIC_BENCHMARK_V2
    assert len(split_sequences([f"s{i}" for i in range(mixed.n_sequences)], 0)["test"]) >= 10
    assert unseen.unseen["n_sequences"] >= 10
    train_cfg, (_, test_cfg) = unseen.synth_config(), unseen.unseen_part()
    assert not set(train_cfg.placements) & set(test_cfg.placements)          # a placement never seen in training
    assert test_cfg.motion.speed_min_m_s >= train_cfg.motion.speed_max_m_s   # and a speed band above the training one


def test_benchmark_v3_is_v2s_design_in_generator_v2s_world():
    from ckanio.data.synthetic.generate import synthesize
    from ckanio.study.matrix import SYNTHETIC_BENCHMARK_V2, SYNTHETIC_BENCHMARK_V3
    assert [c.name for c in SYNTHETIC_BENCHMARK_V3] == [c.name for c in SYNTHETIC_BENCHMARK_V2]
    assert all(c.synth_config().version == 2 for c in SYNTHETIC_BENCHMARK_V3)
    assert all(c.synth_config().version == 1 for c in SYNTHETIC_BENCHMARK_V2)  # v2's walks are as they were
    unseen = SYNTHETIC_BENCHMARK_V3[1]
    test_cfg = unseen.unseen_part()[1]
    assert test_cfg.version == 2 and set(test_cfg.placements) == {"swing"}
    speeds = synthesize(5, test_cfg).body.speed
    moving = speeds > 1.0
    assert moving.mean() > 0.5 and speeds[moving].min() > 1.0 and 1.6 <= np.median(speeds[moving]) <= 2.0
    assert unseen.synth_config().motion.speed_max_m_s <= test_cfg.motion.speed_min_m_s
    mixed = SYNTHETIC_BENCHMARK_V3[0]  # >= 50 test walks per column, the mixed column's from its own world
    assert all(c.unseen["n_sequences"] >= 50 for c in SYNTHETIC_BENCHMARK_V3)
    assert mixed.unseen_part()[1].to_dict() == mixed.synth_config().to_dict()


def test_unseen_walks_are_generated_as_the_fixed_test_split(tmp_path):
    from ckanio import ExperimentConfig, WindowConfig
    from ckanio.engine.plan import resolve
    from ckanio.utils.errors import OutputError
    unseen = (2, SynthConfig(duration_s=8.0, placements=("swing",)))
    root = write_dataset(tmp_path / "d", 4, seed=3, cfg=SynthConfig(duration_s=8.0), unseen=unseen)
    assert json.loads((root / "split.json").read_text()) == {"test": ["unseen_000", "unseen_001"]}
    assert json.loads((root / "synthetic.json").read_text())["unseen"]["n_sequences"] == 2
    for split_seed in (0, 1):
        plan = resolve(ExperimentConfig(data=f"synthetic:{root}", model_args={"channels": [4, 4, 4], "head_hidden": 4},
                                        windows=WindowConfig(stride=50), split_seed=split_seed), tmp_path / "r")
        assert plan.split["test"] == ["unseen_000", "unseen_001"] and len(plan.split["train"]) == 3
    with pytest.raises(OutputError, match="unseen.n_sequences: 2 there, 3 requested"):
        write_dataset(root, 4, seed=3, cfg=SynthConfig(duration_s=8.0), unseen=(3, unseen[1]))
    (root / "split.json").write_text('{"test": ["nobody"]}')
    from ckanio.utils.errors import UsageError
    with pytest.raises(UsageError, match="names sequences that are not there: nobody"):
        resolve(ExperimentConfig(data=f"synthetic:{root}", model_args={"channels": [4, 4, 4], "head_hidden": 4},
                                 windows=WindowConfig(stride=50)), tmp_path / "r")


def test_a_matrix_folder_of_an_older_version_still_resumes(tmp_path):
    from ckanio.study.matrix import prepare
    small = [SyntheticDataset("tiny", "t", 3, 8.0, 5)]
    cfg = MatrixConfig(synthetic_columns(tmp_path, small, gravity_of=None), methods=["ckanio"], synthetic=small)
    old = json.loads(json.dumps(cfg.to_dict()))
    del old["train"]["compile"], old["train"]["precision"], old["synthetic"][0]["unseen"]  # as 2026-12-13 wrote it
    (tmp_path / "matrix.json").write_text(json.dumps(old))
    prepare(cfg, tmp_path, quiet=True)  # no "other settings" error


def test_lr_tuning_on_a_tiny_matrix(tmp_path, tiny_dataset, capsys):
    """--tune-lr: per column and method one validation-only run per LR (never the test split), the lowest
    validation loss wins, is recorded in matrix.json and trains the cell; the ablation column takes its base
    column's LR; another seed's matrix reuses the choice with --tune-from; a rerun tunes nothing again."""
    from ckanio.study.tuning import tune_dir
    grid = [1e-4, 3e-3]
    cfg = MatrixConfig(data_columns([f"ronin:{tiny_dataset}"], gravity_of="tiny"), methods=["ronin-tcn"],
                       train=TrainConfig(**FAST), windows=WindowConfig(stride=20), tune_lr=grid, tune_epochs=1)
    run_matrix(cfg, tmp_path / "m0", quiet=True)
    manifest = json.loads((tmp_path / "m0" / "matrix.json").read_text())
    tuned, table = manifest["tuned_lr"], manifest["tuning"]
    col = cfg.columns[0]
    for m in cfg.methods:
        losses = table["tiny"][m]
        assert set(losses) == {"0.0001", "0.003"}
        from ckanio.study.tuning import rank                             # the rule: lowest, ties to the smaller LR
        assert tuned["tiny"][m] == rank({float(k): v for k, v in losses.items()}, cfg.tune_tie)
        for lr in grid:
            run = tune_dir(tmp_path / "m0", cell_dir(tmp_path / "m0", col, m), lr)
            assert (run / "validation.json").is_file() and not (run / METRICS_JSON).is_file()
            assert not (run / "predictions.h5").exists()  # the test split was never scored
            assert json.loads((run / CONFIG).read_text())["train"]["lr"] == lr
        cell = json.loads((cell_dir(tmp_path / "m0", col, m) / CONFIG).read_text())
        assert cell["train"]["lr"] == tuned["tiny"][m]
    assert tuned["tiny (w/o gravity)"]["ronin-tcn"] == tuned["tiny"]["ronin-tcn"]
    mtime = (tmp_path / "m0" / "matrix.json").stat().st_mtime_ns
    run_matrix(cfg, tmp_path / "m0", quiet=True)  # resumed: nothing tuned or trained again
    assert (tmp_path / "m0" / "matrix.json").stat().st_mtime_ns == mtime
    seed1 = MatrixConfig(**{**cfg.__dict__, "train": TrainConfig(**{**FAST, "seed": 1}),
                            "tune_from": str(tmp_path / "m0")})
    run_matrix(seed1, tmp_path / "m1", quiet=True)
    assert json.loads((tmp_path / "m1" / "matrix.json").read_text())["tuned_lr"] == tuned
    assert not (tmp_path / "m1" / "_tune").exists()
    from workbench.cli import main
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "m0"), str(tmp_path / "m1"), "--json", "--metric", "ate_m"]) == 0
    res = json.loads(capsys.readouterr().out)  # two seeds of one method each: the tuned LR is not the method
    assert {r["method"] for r in res} == {"ronin-tcn"} and all(r["n_seeds"] == 2 for r in res)
    bad = MatrixConfig(**{**cfg.__dict__, "tune_lr": [1e-3, 3e-3], "tune_from": str(tmp_path / "m0")})
    with pytest.raises(RunError, match="another grid"):
        run_matrix(bad, tmp_path / "m2", quiet=True)


def test_resuming_refuses_cells_trained_under_other_settings(tmp_path, tiny_dataset):
    """A matrix made by an older ckanio (its cells' config.json of format 3: baselines read raw input) is refused
    with one line naming the setting, instead of training its pending cells under today's protocol."""
    from ckanio.study.matrix import prepare
    cfg = MatrixConfig(data_columns([f"ronin:{tiny_dataset}"]), methods=["ckanio-noeksa", "tlio"],
                       train=TrainConfig(**FAST), windows=WindowConfig(stride=40))
    out = tmp_path / "m"
    run_matrix(cfg, out, quiet=True)
    prepare(cfg, out, quiet=True)                                        # the same plan: resumes
    cell = cell_dir(out, cfg.columns[0], "tlio")
    stored = json.loads((cell / CONFIG).read_text())
    stored["format_version"] = 3                                         # as an older ckanio wrote it
    for key in ("input_treatment", "warmup_steps", "grad_clip", "xy_stats", "schedule_epochs", "health_every"):
        stored["train"].pop(key)
    (cell / CONFIG).write_text(json.dumps(stored))
    before = sorted(p.name for p in out.rglob("*"))
    with pytest.raises(RunError, match=r"train.input_treatment: 'as-published' in the cell, 'standardised' planned"):
        prepare(cfg, out, quiet=True)
    assert sorted(p.name for p in out.rglob("*")) == before              # nothing written


def _marked(mark: str) -> list[int]:
    """Pids of live processes whose environment holds ``mark`` (the command's tree, wherever it was reparented)."""
    pids = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit() and int(p.name) != os.getpid():
            try:
                if mark.encode() in (p / "environ").read_bytes():
                    state = (p / "stat").read_text().split()[2]
                    if state != "Z":
                        pids.append(int(p.name))
            except OSError:
                continue
    return pids


@pytest.mark.slow  # a real matrix of worker processes, signalled (20-60 s)
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_reproduce_jobs_and_every_worker_within_seconds(sig, tmp_path, tiny_dataset):
    from conftest import sigint_default
    out, mark = tmp_path / "m", f"CKANIO_SIGNAL_TEST_{os.getpid()}_{int(sig)}"
    args = [sys.executable, "-m", "workbench", "reproduce", "--out", str(out), "--data", f"ronin:{tiny_dataset}",
            "--methods", "ckanio-noeksa,tlio,ronin-resnet,imunet,ronin-tcn", "--jobs", "2", "--epochs", "2",
            "--windows-per-epoch", "64", "--batch-size", "32", "--lr", "1e-3", "--val-windows", "32", "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), mark: "1"}
    proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=sigint_default)
    def finished():  # a cell's metrics.json is final once it holds the cell's timings (written last)
        return {p: p.read_bytes() for p in out.glob("*/*/metrics.json") if b"wall_seconds" in p.read_bytes()}
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not finished():
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.2)
    done = finished()
    assert 1 <= len(done) < 5 and len(_marked(mark)) >= 3       # the parent and its two workers
    proc.send_signal(sig)
    proc.wait(timeout=20)                                         # the parent ends within seconds ...
    assert wait_for(lambda: not _marked(mark), timeout=10), _marked(mark)  # ... and no worker outlives it
    err = proc.stderr.read().decode()
    assert proc.returncode != 0 and "Traceback" not in err, err
    assert {p: p.read_bytes() for p in done} == done              # finished cells intact
    assert len(list(out.glob("*/*/metrics.json"))) < 5            # the queued cells did not all run
    r = subprocess.run([sys.executable, "-m", "workbench", "reproduce", str(out), "--status"], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "finished" in r.stdout            # resumable: the matrix reads as before
