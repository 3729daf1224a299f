"""Rerun recordings, read back with rerun's own reader and CLI."""

import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import sigint_default  # noqa: E402
from rrd_read import points, read_rrd, strips

from ckanio.models.layers.chebykan import chebykan_layers
from ckanio.utils.errors import RunError
from workbench import run_view
from workbench.rerun.recording import write_recording
from workbench.rerun.web_viewer import rerun_binary

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def rrd(tiny_run, tmp_path_factory):
    return write_recording([tiny_run], tmp_path_factory.mktemp("rec") / "rec.rrd", quiet=True)


@pytest.fixture(scope="module")
def logged(rrd):
    return read_rrd(rrd)


def test_verify_and_entities(rrd, logged, tiny_run):
    r = subprocess.run([str(rerun_binary()), "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    view = run_view.RunView.load(tiny_run)
    for seq in view.sequences():
        for suffix in ("world/gt/path", "world/ckanio/path", "world/ckanio/now", "topdown/ckanio", "error/ckanio",
                       "pde_time/ckanio", "pde_distance/ckanio", "velocity/x/gt", "velocity/y/ckanio",
                       "imu/world/gyro/x", "imu/world/acc/z", "imu/device/gyro/y", "metrics", "metrics_bar/ate_m"):
            assert f"/{seq}/{suffix}" in logged, f"/{seq}/{suffix} missing"
    assert "/model/ckanio/chebykan/basis" in logged
    epochs = logged["/model/ckanio/training/val_loss"]
    assert list(epochs["epoch"]) == [1, 2] and len(epochs["Scalars:scalars"]) == 2  # the epoch timeline
    # the training-health record (ckanio/explain/health.py) on the step timeline, its heatmaps and verdicts
    from ckanio.explain.health import read_health, verdicts
    h = read_health(tiny_run)
    series = logged["/model/ckanio/health/log10_update_ratio/stem_0"]
    assert list(series["step"]) == list(h["step"])
    assert np.allclose(series["Scalars:scalars"], np.log10(h["update_ratio"][:, 0]).reshape(-1, 1).tolist(), atol=1e-6)
    assert "/model/ckanio/health/heatmap/saturation" in logged
    assert verdicts(h)[0] in str(logged["/model/ckanio/health/verdicts"])


def test_trajectory_equals_predictions(logged, tiny_run):
    view = run_view.RunView.load(tiny_run)
    for seq, pred in view.predictions.items():
        now = points(logged[f"/{seq}/world/ckanio/now"]["Points3D:positions"])
        assert len(pred["t"]) <= 5000  # tiny sequences are logged at full rate
        np.testing.assert_array_equal(now[:, :2], pred["p_pred"].astype(np.float32))
        gt = points(logged[f"/{seq}/world/gt/now"]["Points3D:positions"])
        np.testing.assert_array_equal(gt[:, :2], pred["p_gt"].astype(np.float32))
        times = np.array(logged[f"/{seq}/world/ckanio/now"]["time"], dtype="timedelta64[ns]").astype(np.int64) / 1e9
        np.testing.assert_allclose(times, pred["t"], atol=2e-6)  # rerun stores durations in whole ns; float s -> ns rounds
        err = np.array(logged[f"/{seq}/error/ckanio"]["Scalars:scalars"]).ravel()
        np.testing.assert_allclose(err, np.linalg.norm(pred["p_pred"] - pred["p_gt"], axis=1), rtol=1e-12)


def test_activation_curves_equal_the_models_phi(logged, tiny_run):
    view = run_view.RunView.load(tiny_run)
    x = run_view.x_grid()
    for name, layer in chebykan_layers(view.model):
        got = strips(logged[f"/model/ckanio/chebykan/{name}/learned"]["LineStrips2D:strips"][0])
        assert len(got) == layer.in_channels
        # independent evaluation: the layer's response to a constant input on one channel
        length = 8 * layer.kernel_size
        j = (length // 2) // layer.stride  # an output whose receptive field lies inside the input
        for c in (0, layer.in_channels - 1):
            xs = torch.zeros(len(x), layer.in_channels, length, dtype=torch.float64)
            base = layer.double()(xs)[:, :, j]
            xs[:, c] = torch.as_tensor(x)[:, None]
            phi0 = layer.activation_curves(torch.zeros(1, dtype=torch.float64))[:, c, 0]
            response = (layer(xs)[:, :, j] - base + phi0).mean(1).detach().numpy()
            layer.float()
            np.testing.assert_allclose(got[c][:, 0], x.astype(np.float32))
            np.testing.assert_allclose(-got[c][:, 1], response, atol=1e-5)
        assert f"/model/ckanio/chebykan/{name}/init" in logged
        assert f"/model/ckanio/epochs/{name}/curves" in logged and f"/model/ckanio/epochs/{name}/importance" in logged
        imp = logged[f"/model/ckanio/chebykan/{name}/importance"]["Tensor:data"][0][0]
        assert list(imp["shape"]) == [layer.out_channels, layer.in_channels]


def test_eksa_map_equals_the_models_attention(logged, tiny_run):
    view = run_view.RunView.load(tiny_run)
    seq = view.sequences()[0]
    pred = view.predictions[seq]
    k = run_view.chosen_windows(pred)[0]
    approx = np.array(logged[f"/model/ckanio/eksa/{seq}/w{k:05d}/approx"]["Tensor:data"][0][0]["buffer"], dtype=np.float32)
    model = view.model
    x = torch.from_numpy(np.ascontiguousarray(pred["features"][pred["window_start"][k]:][:200].T))[None]
    with torch.no_grad():
        h = model.backbone(x).transpose(1, 2)
        q, kk = model.eksa.q(h), model.eksa.k(h)
        from ckanio.models.layers.eksa import feature_map
        a = feature_map(q, model.eksa.order) @ feature_map(kk, model.eksa.order).transpose(1, 2)
        a = (a / a.sum(-1, keepdim=True))[0].numpy()
    np.testing.assert_allclose(approx.reshape(a.shape), a, rtol=1e-5)
    # the worst velocity window is among those recorded
    worst = int(np.argmax(np.linalg.norm(pred["v_pred"] - pred["v_gt"], axis=1)))
    assert f"/model/ckanio/eksa/{seq}/w{worst:05d}/exact" in logged


def test_recording_twice_is_identical(rrd, tiny_run, tmp_path):
    again = write_recording([tiny_run], tmp_path / "again.rrd", quiet=True)
    r = subprocess.run([str(rerun_binary()), "rrd", "compare", "--unordered", str(rrd), str(again)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


def test_comparison_recording_holds_every_model(tiny_run, tmp_path):
    import shutil
    other = tmp_path / "other"
    shutil.copytree(tiny_run, other)
    out = write_recording([tiny_run, other], tmp_path / "cmp.rrd", quiet=True)
    logged = read_rrd(out)
    seq = run_view.RunView.load(tiny_run).sequences()[0]
    assert f"/{seq}/world/ckanio.{tiny_run.name}/path" in logged and f"/{seq}/world/ckanio.other/path" in logged


@pytest.mark.parametrize("damage", ["missing_predictions", "corrupt_checkpoint", "missing_metrics"])
def test_bad_run_folder_one_error_nothing_written(tiny_run, tmp_path, damage):
    import shutil
    bad = tmp_path / "bad"
    shutil.copytree(tiny_run, bad)
    {"missing_predictions": lambda: (bad / "predictions.h5").unlink(),
     "corrupt_checkpoint": lambda: (bad / "checkpoint.pt").write_bytes(b"garbage"),
     "missing_metrics": lambda: (bad / "metrics.csv").unlink()}[damage]()
    out = tmp_path / "out.rrd"
    with pytest.raises(RunError):
        write_recording([bad], out, quiet=True)
    assert not out.exists() and not list(tmp_path.glob("*.tmp"))
    r = subprocess.run([sys.executable, "-m", "workbench.cli", "record", str(bad), "--out", str(out)],
                       capture_output=True, text=True, cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and str(bad) in r.stderr
    assert not out.exists()


def _port_free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


def test_view_rerun_serves_and_ctrl_c_stops_everything(rrd):
    proc = subprocess.Popen([sys.executable, "-m", "workbench.cli", "view", str(rrd), "--rerun"], cwd=ROOT, preexec_fn=sigint_default,
                            env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/\?url=\S*127\.0\.0\.1%3A(\d+)", line)
        assert m, line
        web, grpc = int(m.group(1)), int(m.group(2))
        with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=10) as resp:
            assert resp.status == 200
        children = subprocess.run(["pgrep", "-f", "--", f"--web-viewer-port {web}"], capture_output=True, text=True).stdout.split()
        assert children
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)
    time.sleep(0.5)
    assert not subprocess.run(["pgrep", "-f", "--", f"--web-viewer-port {web}"], capture_output=True, text=True).stdout.split()
    assert _port_free(web) and _port_free(grpc)


def test_baseline_without_chebykan_records_and_compares(tiny_run, resnet_run, tmp_path):
    out = write_recording([tiny_run, resnet_run], tmp_path / "mixed.rrd", quiet=True)
    logged = read_rrd(out)
    seq = run_view.RunView.load(tiny_run).sequences()[0]
    assert f"/{seq}/world/ronin-resnet/path" in logged and f"/{seq}/world/ckanio/path" in logged
    # a baseline has no activations or EKSA maps; only its training health
    assert not [e for e in logged if e.startswith("/model/ronin-resnet") and not e.startswith("/model/ronin-resnet/health")]
    assert "/model/ronin-resnet/health/verdicts" in logged
