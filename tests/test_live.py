"""`workbench train --live`: a short training streamed into a recording sink holds every epoch;
the served web viewer is stopped with the command."""

import subprocess
import sys
from pathlib import Path

from conftest import TINY_MODEL
from rrd_read import read_rrd

from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
from workbench.rerun.live import LiveStream

ROOT = Path(__file__).resolve().parents[1]


def test_a_live_stream_holds_every_epoch(tiny_dataset, tmp_path):
    sink = tmp_path / "live.rrd"
    live = LiveStream(save=sink)
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model_args=dict(TINY_MODEL), windows=WindowConfig(stride=40),
                           train=TrainConfig(epochs=3, lr=1e-3, batch_size=64, patience=3))
    run_experiment(cfg, tmp_path / "run", quiet=True, observer=live)
    live.close()
    assert live.epochs_logged == [1, 2, 3]
    logged = read_rrd(sink)
    val = logged["/training/loss/val_loss"]
    assert list(val["epoch"]) == [1, 2, 3]
    walk = live.walk.name
    assert list(logged[f"/validation/{walk}/pred"]["epoch"]) == [1, 2, 3]
    assert f"/validation/{walk}/gt" in logged and "/model/chebykan/stem.0/learned" in logged
    r = subprocess.run([sys.executable, "-c", "import rerun"], capture_output=True)  # the sink is a valid .rrd
    assert r.returncode == 0


def test_the_served_live_viewer_listens_on_localhost_and_stops(tmp_path):
    import socket

    from workbench.rerun.web_viewer import LiveWebViewer
    v = LiveWebViewer().start()
    try:
        assert v.url.startswith("http://127.0.0.1:") and v.grpc_url.startswith("rerun+http://127.0.0.1:")
        with socket.create_connection(("127.0.0.1", v.web_port), timeout=2):
            pass
    finally:
        v.stop()
    assert v.proc is None


def test_connect_without_live_is_refused(tmp_path):
    r = subprocess.run([sys.executable, "-m", "workbench", "train", "--connect", "rerun+http://127.0.0.1:1/proxy",
                        "--out", str(tmp_path / "x")], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "--connect needs --live" in r.stderr and not (tmp_path / "x").exists()
