"""The defects a full read of the house found, one test each (each failed before its fix):
recordings carry no wall-clock timeline, no checkpoint is unpickled with code, the Rerun viewer's
stderr cannot block it, Slurm's silence is not a dead job, a failed cell stops the matrix now,
skipped sequence folders are named, stream inference keeps nothing, incomplete attributions warn,
`record --out DIR` is one line, `analyze` uses the dataset identity, the viewer's window input
has RNIN's history, and a run's data is found from any directory."""

from __future__ import annotations

import ast
import json
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY_MODEL

ROOT = Path(__file__).resolve().parents[1]


def wb(*args, cwd=None, env=None):
    return subprocess.run([sys.executable, "-m", "workbench", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or ROOT, env=env)


# --- the recording ------------------------------------------------------------------------------

def test_a_recording_has_no_wall_clock_timeline(tiny_run, tmp_path):
    import rerun as rr

    from workbench.rerun.recording import write_recording
    assert (tiny_run / "epochs.h5").is_file()  # the epoch timeline is in it
    out = write_recording([tiny_run], tmp_path / "r.rrd", quiet=True)
    names = set()
    for chunk in rr.chunk.RrdReader(str(out)).stream().to_chunks():
        names |= set(chunk.to_record_batch().schema.names)
    assert "epoch" in names and not {"log_time", "log_tick"} & names, sorted(names)


# --- checkpoints ----------------------------------------------------------------------------------

def test_every_torch_load_refuses_code():
    """torch.load unpickles arbitrary objects unless weights_only=True: a foreign run folder could run code."""
    bad = []
    for f in [*(ROOT / "ckanio").rglob("*.py"), *(ROOT / "workbench").rglob("*.py")]:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "load" \
                    and getattr(getattr(node.func, "value", None), "id", "") == "torch":
                kw = {k.arg: k.value for k in node.keywords}
                if not (isinstance(kw.get("weights_only"), ast.Constant) and kw["weights_only"].value is True):
                    bad.append(f"{f.relative_to(ROOT)}:{node.lineno}")
    assert not bad, bad


def test_a_run_still_training_with_a_code_carrying_checkpoint_is_refused(tiny_run, tmp_path):
    """The viewer's still-training path reads the checkpoint with weights_only=True: a pickle that would run
    code is a RunError and runs nothing."""
    import pickle

    from ckanio.utils.errors import RunError
    from workbench.run_view import RunView

    run = tmp_path / "training"
    shutil.copytree(tiny_run, run)
    for name in ("predictions.h5", "metrics.csv", "metrics.json"):
        (run / name).unlink()
    marker = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):
            return (Path.touch, (marker,))

    with open(run / "checkpoint.pt", "wb") as f:
        pickle.dump({"model": "ckanio", "payload": Payload()}, f)
    with pytest.raises(RunError, match="corrupt checkpoint"):
        RunView.load(run)
    assert not marker.exists()


# --- the Rerun web viewer's stderr ------------------------------------------------------------------

def test_a_chatty_viewer_binary_does_not_block(tmp_path, monkeypatch):
    """The viewer's stderr goes to a file, not a pipe nobody reads (a pipe blocks its writer after 64 KiB)."""
    from workbench.rerun import web_viewer

    fake = tmp_path / "rerun"
    fake.write_text(textwrap.dedent(f"""\
        #!{sys.executable}
        import socket, sys, time
        port = int(sys.argv[sys.argv.index("--web-viewer-port") + 1])
        sys.stderr.write("a line of viewer chatter\\n" * 40_000)  # about 1 MB before it listens
        sys.stderr.flush()
        s = socket.socket(); s.bind(("127.0.0.1", port)); s.listen(); time.sleep(60)
        """))
    fake.chmod(0o755)
    rrd = tmp_path / "x.rrd"
    rrd.write_bytes(b"RRF0")
    monkeypatch.setattr(web_viewer, "rerun_binary", lambda: fake)
    viewer = web_viewer.RerunWebViewer(rrd)
    try:
        viewer.start(timeout_s=20)
        assert viewer.running() and viewer.stderr_tail(1) == ["a line of viewer chatter"]
    finally:
        viewer.stop()
    assert viewer.proc is None


# --- Slurm: a job Slurm says nothing about is not dead ----------------------------------------------

def test_a_job_slurm_does_not_answer_for_is_not_resubmitted(tmp_path):
    from ckanio.study import launch

    record = {"job_id": "4242_0", "launcher": "slurm"}
    assert launch.job_state(tmp_path, record, {}) == "unknown"  # sacct failed or does not know the job: in flight
    for alive in ("PENDING", "RUNNING", "REQUEUED", "PREEMPTED"):
        assert launch.job_state(tmp_path, record, {"4242_0": alive}) == "alive"
    for dead in ("FAILED", "CANCELLED by 1000", "TIMEOUT", "NODE_FAIL", "COMPLETED", "OUT_OF_MEMORY"):
        assert launch.job_state(tmp_path, record, {"4242_0": dead}) == "dead", dead


def test_a_stale_cell_folder_is_never_deleted(tmp_path, tiny_dataset):
    """A cell folder with our marker and no config.json may belong to a job that is just starting: the cell runs
    into it without deleting anything."""
    from ckanio.config.train import TrainConfig
    from ckanio.data.windows import WindowConfig
    from ckanio.storage.ownership import claim_dir
    from ckanio.study.matrix import (
        MatrixConfig,
        cell_dir,
        data_columns,
        prepare,
        run_cell,
    )

    cfg = MatrixConfig(data_columns([f"ronin:{tiny_dataset}"]), methods=["ronin-lstm"],
                       train=TrainConfig(epochs=1, windows_per_epoch=32, batch_size=16, lr=1e-3, val_windows=16),
                       windows=WindowConfig(stride=50))
    out = tmp_path / "m"
    prepare(cfg, out, quiet=True)
    path = cell_dir(out, cfg.columns[0], "ronin-lstm")
    claim_dir(path, "run")
    (path / "another_jobs_log.txt").write_text("still here")
    run_cell(json.loads(json.dumps(cfg.to_dict())), cfg.columns[0].name, "ronin-lstm", str(out), quiet=True)
    assert (path / "metrics.json").is_file() and (path / "another_jobs_log.txt").read_text() == "still here"


# --- a failed local cell stops the matrix at once ---------------------------------------------------------

def test_a_failed_cell_stops_the_running_ones(tmp_path, tiny_dataset):
    from ckanio.config.train import TrainConfig
    from ckanio.data.windows import WindowConfig
    from ckanio.study.matrix import (
        MatrixConfig,
        cell_dir,
        cell_state,
        data_columns,
        run_matrix,
    )
    from ckanio.utils.errors import DataError

    broken = tmp_path / "broken"
    shutil.copytree(tiny_dataset, broken)
    first = sorted(p for p in broken.iterdir() if p.is_dir())[0]
    (first / "data.hdf5").write_bytes(b"not an hdf5 file")
    cfg = MatrixConfig(data_columns([f"ronin:{tiny_dataset}", f"ronin:{broken}"]), methods=["ckanio"],
                       train=TrainConfig(epochs=50, windows_per_epoch=4000, batch_size=64, lr=1e-3),  # minutes
                       windows=WindowConfig(stride=20))
    t0 = time.monotonic()
    with pytest.raises(DataError, match="data.hdf5"):
        run_matrix(cfg, tmp_path / "m", jobs=2, quiet=True)
    assert time.monotonic() - t0 < 90  # not the minutes the long cell would take
    assert cell_state(cell_dir(tmp_path / "m", cfg.columns[0], "ckanio")) != "done"


# --- datasets: skipped folders are named --------------------------------------------------------------

def test_folders_outside_the_layout_are_named(tmp_path, tiny_dataset, capsys):
    from ckanio.data.dataset import load_dataset
    from ckanio.data.summary import inspect_dataset

    data = tmp_path / "walks"
    shutil.copytree(tiny_dataset, data)
    (data / "notes").mkdir()
    (data / "notes" / "readme.txt").write_text("my notes")
    (data / ".cache").mkdir()
    seqs = load_dataset(f"ronin:{data}")
    err = capsys.readouterr().err
    assert len(seqs) == 15
    assert err.count("\n") == 1 and "skipped 1 folder(s)" in err and "notes" in err and "info.json and data.hdf5" in err
    assert str(data) in err and ".cache" not in err
    rows = {r["sequence"]: r for r in inspect_dataset(f"ronin:{data}")}
    assert rows["notes"]["status"].startswith("skipped: not a ronin sequence")


# --- stream inference keeps nothing ---------------------------------------------------------------------

def test_stream_inference_writes_as_it_goes(tiny_run, tiny_dataset, tmp_path):
    from ckanio.data.dataset import load_dataset
    from ckanio.deploy.infer import infer_stream

    seqs = load_dataset(f"ronin:{tiny_dataset}")[:6]  # 2 minutes of IMU, one stream
    out = tmp_path / "traj.csv"
    tmp = out.with_name(out.name + ".tmp")
    seen_on_disk = []

    def samples():
        t0 = 0.0
        for k, seq in enumerate(seqs):
            for i in range(len(seq.t)):
                if k == len(seqs) - 1 and i == len(seq.t) - 1:  # just before the stream ends
                    seen_on_disk.append(tmp.read_text().count("\n") if tmp.exists() else -1)
                yield t0 + seq.t[i] - seq.t[0], seq.gyro[i], seq.acc[i], seq.q_world_device[i]
            t0 += seq.t[-1] - seq.t[0] + 0.005

    count = []
    n = infer_stream(tiny_run, samples(), out, "torch", quiet=True, on_estimate=lambda e: count.append(e.t))
    rows = out.read_text().strip().splitlines()
    assert isinstance(n, int) and n == len(count) == len(rows) - 1 > 1000
    # the rows were on disk before the stream ended: at most a write buffer (8 KiB, < 400 rows) held back
    assert 0 <= n - seen_on_disk[0] < 400, (n, seen_on_disk)
    assert not tmp.exists()


def test_a_failing_stream_leaves_nothing(tiny_run, tmp_path):
    from ckanio.deploy.infer import infer_stream
    from ckanio.utils.errors import DataError

    def samples():
        yield 0.0, np.zeros(3), np.array([0, 0, 9.81]), np.array([1.0, 0, 0, 0])
        raise DataError(tmp_path / "imu.csv", "row 2: non-numeric value")

    out = tmp_path / "traj.csv"
    with pytest.raises(DataError):
        infer_stream(tiny_run, samples(), out, "torch", quiet=True)
    assert list(tmp_path.iterdir()) == []


# --- attribution that does not converge says so -----------------------------------------------------------

def test_integrated_gradients_warn_when_max_steps_run_out():
    import torch

    from ckanio.explain.attribution import AttributionWarning, attribute

    class Wiggly(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.w = torch.nn.Parameter(torch.ones(1))

        def forward(self, x):  # (B, 6, L) -> (B, 2): a function no 2-point quadrature integrates exactly
            s = (torch.sin(7 * x) * self.w).sum(dim=(1, 2))
            return torch.stack([s, torch.cos(3 * s)], 1)

    x = torch.randn(1, 6, 20, dtype=torch.float64)
    with pytest.warns(AttributionWarning, match="without completeness"):
        a = attribute(Wiggly().double(), x, "vx", "zero", steps=2, max_steps=2, tolerance=1e-9)
    assert not a.converged and a.completeness_error > 1e-9
    good = attribute(Wiggly().double(), x, "vx", "zero", steps=64, max_steps=4096, tolerance=0.01)
    assert good.converged


# --- record --out onto a folder --------------------------------------------------------------------------

def test_record_onto_a_folder_is_one_line(tiny_run, tmp_path):
    (tmp_path / "x.rrd").mkdir()
    r = wb("record", tiny_run, "--out", tmp_path / "x.rrd")
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "is a folder" in r.stderr and list((tmp_path / "x.rrd").iterdir()) == []


# --- analyze: "the same walks" is the dataset's identity ---------------------------------------------------

def _pointed_at(run: Path, where: Path, data: Path) -> Path:
    shutil.copytree(run, where)
    cfg = json.loads((where / "config.json").read_text())
    cfg["data"]["spec"] = f"ronin:{data}"
    cfg["data"].pop("resolved", None)
    (where / "config.json").write_text(json.dumps(cfg))
    return where


def test_analyze_compares_by_dataset_identity(tiny_run, tiny_dataset, tmp_path):
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    from ckanio.explain.analysis import analyze
    from ckanio.utils.errors import UsageError

    renamed = tmp_path / "copy-of-the-walks"  # the same walks under another name: the same data
    shutil.copytree(tiny_dataset, renamed)
    same = _pointed_at(tiny_run, tmp_path / "same", renamed)
    assert analyze([tiny_run, same]).models == ["ckanio", "ckanio (same)"]
    other_data = write_dataset(tmp_path / "other" / tiny_dataset.name, n_sequences=15, seed=99,
                               cfg=SynthConfig(duration_s=20.0))  # other walks, same folder and walk names
    other = _pointed_at(tiny_run, tmp_path / "other-run", other_data)
    with pytest.raises(UsageError, match="other test walks"):
        analyze([tiny_run, other])


# --- the viewer's window input has RNIN's history -----------------------------------------------------------

def test_the_viewers_window_input_is_the_models_input():
    import torch

    from ckanio.explain.attribution import model_input
    from workbench.run_view import RunView

    rng = np.random.default_rng(0)
    pred = {"features": rng.normal(size=(1000, 6)).astype(np.float32), "window_start": np.arange(0, 800, 10)}
    view = RunView(Path("r"), "rnin", {"windows": {"window": 50, "history": 3}}, torch.nn.Linear(1, 1), None,
                   {"walk": pred}, {})
    x = view.window_input("walk", 40)
    assert x.shape == (1, 6, 150)
    torch.testing.assert_close(x, model_input(pred, 40, 50, 3))
    np.testing.assert_array_equal(x[0, :, -50:].numpy(), pred["features"][400:450].T)


# --- a run's data is found from any directory ---------------------------------------------------------------

def test_a_run_finds_its_data_from_another_directory(tmp_path, monkeypatch):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    from ckanio.engine.execute import evaluate_run
    from ckanio.explain.analysis import analyze
    from ckanio.storage.run_folder import run_data
    from ckanio.utils.errors import DataError

    start = tmp_path / "start"
    start.mkdir()
    monkeypatch.chdir(start)
    write_dataset(Path("sessions/_data/walks"), n_sequences=4, seed=3, cfg=SynthConfig(duration_s=12.0))
    cfg = ExperimentConfig(data="synthetic:sessions/_data/walks", model="ckanio", model_args=dict(TINY_MODEL),
                           windows=WindowConfig(stride=40), train=TrainConfig(epochs=1, lr=1e-3, batch_size=64,
                                                                              epoch_snapshots=False))
    run_experiment(cfg, Path("sessions/run"), quiet=True)
    run = start / "sessions" / "run"
    recorded = json.loads((run / "config.json").read_text())["data"]
    assert recorded["spec"] == "synthetic:sessions/_data/walks"  # as given, and beside it where that was
    assert recorded["resolved"] == f"synthetic:{start / 'sessions/_data/walks'}"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert run_data(run) == recorded["resolved"]
    a = analyze([run])
    assert "placement" in a.windows and not any("not found" in n for n in a.notes)
    evaluate_run(run, quiet=True)  # re-scores from here too
    shutil.rmtree(start / "sessions" / "_data")
    with pytest.raises(DataError, match="is not found"):
        run_data(run)
    notes = analyze([run]).notes
    assert any("data was not found" in n and "sessions/_data/walks" in n for n in notes), notes


def test_a_100_hz_stream_into_a_200_hz_model_follows_the_rate_rule(tiny_run, tiny_dataset, tmp_path):
    """The stream is brought to the run's rate as to_rate brings a recording (linear, slerp): the same estimates as
    streaming the walk that to_rate resampled; a faster stream is refused with one line, nothing written."""
    from dataclasses import replace

    from ckanio.data.dataset import load_dataset
    from ckanio.data.resample import to_rate
    from ckanio.deploy.infer import infer_stream
    from ckanio.utils.errors import DataError
    seq = load_dataset(f"ronin:{tiny_dataset}")[0]
    slow = replace(seq, t=seq.t[::2], gyro=seq.gyro[::2], acc=seq.acc[::2], q_world_device=seq.q_world_device[::2],
                   p_world=seq.p_world[::2], v_world=None)
    assert abs(slow.rate_hz - 100) < 1

    def stream(s):
        got = []
        infer_stream(tiny_run, zip(s.t, s.gyro, s.acc, s.q_world_device), None, "torch", quiet=True,
                     on_estimate=got.append)
        return got

    resampled, direct = stream(to_rate(slow, 200.0)), stream(slow)
    assert len(direct) == len(resampled) > 50
    assert np.allclose([e.v for e in direct], [e.v for e in resampled], atol=1e-4)
    fast = replace(seq, t=seq.t / 2)                                          # the same samples at 400 Hz
    out = tmp_path / "traj.csv"
    with pytest.raises(DataError, match="400 Hz, above the model's 200 Hz"):
        infer_stream(tiny_run, zip(fast.t, fast.gyro, fast.acc, fast.q_world_device), out, "torch", quiet=True,
                     where="imu.csv")
    assert list(tmp_path.iterdir()) == []
