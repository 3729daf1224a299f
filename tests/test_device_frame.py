"""The device's heading frame (ckanio/models/device_frame.py, geometry.device_heading): the twist heading against an
independent construction for flat, upright and rolled phones; every learned model wrapped is exactly equivariant to
rotations about z; the frame is the phone's heading and its left; a run plans the heading channels, standardises
only what the inner model reads, trains, evaluates, streams like its batch predictions and exports to ONNX."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from ckanio.models import create_model
from ckanio.models.device_frame import DeviceFrameModel
from ckanio.models.registry import list_models, model_info
from ckanio.utils.errors import UsageError
from ckanio.utils.geometry import device_heading, quat_from_rotvec, quat_mul, quat_rotate, quat_twist_yaw
from tests.conftest import TINY_MODEL
from tests.test_canonical_frame import _args, act, group


def _phone(psi: np.ndarray, tilt: np.ndarray, roll: np.ndarray | None = None) -> np.ndarray:
    """q_world_device of a phone yawed by psi, its top raised towards the face by ``tilt`` (about device x) and,
    before that, turned about its own long axis (device y) by ``roll``."""
    n = len(psi)
    q = quat_from_rotvec(np.stack([np.zeros(n), np.zeros(n), psi], 1))
    q = quat_mul(q, quat_from_rotvec(np.stack([tilt, np.zeros(n), np.zeros(n)], 1)))
    if roll is not None:
        q = quat_mul(q, quat_from_rotvec(np.stack([np.zeros(n), roll, np.zeros(n)], 1)))
    return q


def test_the_heading_is_where_the_phone_faces_flat_or_upright():
    rng = np.random.default_rng(0)
    psi = rng.uniform(-math.pi, math.pi, 200)
    tilt = rng.uniform(-1.4, 1.4, 200)                     # flat to nearly upright, either way
    q = _phone(psi, tilt)
    np.testing.assert_allclose(np.cos(quat_twist_yaw(q) - psi), 1.0, atol=1e-12)
    h = device_heading(q)
    y = quat_rotate(q, np.broadcast_to([0.0, 1.0, 0.0], (200, 3)))
    y_h = y[:, :2] / np.linalg.norm(y[:, :2], axis=1, keepdims=True)   # below 90 deg of tilt: y's own projection
    np.testing.assert_allclose(h[:, :2], y_h, atol=1e-9)
    np.testing.assert_allclose(h[:, 2], 0.0)
    # past upright (the top tilted back beyond vertical) y's projection points backwards, the twist still forwards
    q = _phone(psi, np.full(200, 1.9))
    y = quat_rotate(q, np.broadcast_to([0.0, 1.0, 0.0], (200, 3)))
    forward = np.stack([-np.sin(psi), np.cos(psi)], 1)
    assert (np.sum(y[:, :2] * forward, 1) < 0).all()
    np.testing.assert_allclose(device_heading(q)[:, :2], forward, atol=1e-9)
    # an upright phone turned about its long axis faces the way its screen's back does: a yaw of the heading
    up = _phone(psi, np.full(200, math.pi / 2), np.full(200, 0.3))
    back = quat_rotate(up, np.broadcast_to([0.0, 0.0, -1.0], (200, 3)))[:, :2]     # the camera's direction
    np.testing.assert_allclose(device_heading(up)[:, :2], back / np.linalg.norm(back, axis=1, keepdims=True), atol=1e-9)


def _windows(b: int = 3, channels: int = 6, length: int = 200, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(b, channels + 3, length, generator=g, dtype=torch.float64)
    x[:, 5] += 9.81
    ang = torch.rand(b, 1, generator=g, dtype=torch.float64) * 6.28 + 0.2 * torch.randn(b, length, generator=g,
                                                                                         dtype=torch.float64)
    x[:, -3], x[:, -2], x[:, -1] = torch.cos(ang), torch.sin(ang), 0.0
    return x


LEARNED = [n for n in list_models() if n != "pdr"]


@pytest.mark.parametrize("name", LEARNED)
def test_every_learned_model_wraps_and_is_exactly_equivariant_to_yaw(name):
    torch.manual_seed(0)
    m = create_model(name, frame="device", **_args(name)).double().eval()
    assert isinstance(m, DeviceFrameModel) and m.recorded_args()["frame"] == "device" and m.heading_channels == 3
    kinds = m.kinds + ("vector",)                              # the heading turns with the world
    x = _windows(length=200 * getattr(m, "context_windows", 1))
    with torch.no_grad():
        y = m(x)
        for theta in (0.4, 2.9, -1.7):
            g = group(theta, False, torch.float64)
            torch.testing.assert_close(m(act(x, g, kinds)), torch.cat([y[:, :2] @ g.T, y[:, 2:]], 1),
                                       atol=1e-9, rtol=1e-9)


def test_the_frame_is_the_target_window_s_heading_and_its_left():
    torch.manual_seed(0)
    m = create_model("ckanio", frame="device", **_args("ckanio")).double().eval()
    x = _windows(b=2)
    x[:, -3:, :] = 0.0
    x[0, -3, :], x[1, -2, :150], x[1, -3, 150:] = 1.0, 1.0, -1.0   # window 1: facing +y, then -x for the last 50
    f = m.frame(x)
    torch.testing.assert_close(f[0], torch.tensor([[1.0, 0.0], [0.0, 1.0]], dtype=torch.float64))
    e1 = torch.tensor([-50.0, 150.0], dtype=torch.float64) / math.hypot(50, 150)
    torch.testing.assert_close(f[1, 0], e1)
    torch.testing.assert_close(f[1, 1], torch.stack([-e1[1], e1[0]]))
    # the inner model reads what the frame makes of the other channels, never the heading itself
    seen = {}
    m.inner.register_forward_pre_hook(lambda mod, args: seen.setdefault("x", args[0]))
    with torch.no_grad():
        m(x)
    assert seen["x"].shape[1] == 6
    torch.testing.assert_close(seen["x"][1, 3:5], torch.einsum("ij,jt->it", f[1], x[1, 3:5]))


def test_closed_forms_and_bad_frames_are_refused():
    with pytest.raises(UsageError, match="closed form"):
        create_model("pdr", frame="device")
    with pytest.raises(UsageError, match="world, canonical or device"):
        create_model("ckanio", frame="phone", **_args("ckanio"))
    with pytest.raises(UsageError, match="frame canonical"):
        create_model("ckanio", frame="device", frame_hidden=8, **_args("ckanio"))


def test_a_run_plans_the_heading_trains_evaluates_and_streams_as_its_batch(tiny_dataset, tmp_path):
    import csv

    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.data.dataset import load_dataset
    from ckanio.deploy.infer import infer_stream
    from ckanio.storage.run_folder import load_model, read_config, read_predictions
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio",
                           model_args={"frame": "device", "head": "polar", **TINY_MODEL},
                           windows=WindowConfig(stride=40),
                           train=TrainConfig(epochs=1, batch_size=64, lr=1e-3, loss="speed-heading",
                                             epoch_snapshots=False, health_every=0))
    run = tmp_path / "run"
    run_experiment(cfg, run, quiet=True)
    c = read_config(run)
    assert c["windows"]["device_heading"] is True and c["model"]["args"]["frame"] == "device"
    model = load_model(run, "checkpoint.pt").eval()
    assert isinstance(model, DeviceFrameModel)
    assert model.inner.inner.input_mean.shape == (6,)        # the polar head inside; stats of what it reads
    preds = read_predictions(run)
    name, rec = next(iter(preds.items()))
    assert rec["v_pred"].shape[1] == 2 and np.isfinite(rec["v_pred"]).all()
    seq = next(s for s in load_dataset(f"ronin:{tiny_dataset}") if s.name == name)
    # the frame evaluation keeps is the phone's heading over each window, and the viewer says which frame it is
    from ckanio.eval.heading_fusion import window_phone_heading
    from workbench.viewer.data import ViewerData
    want = window_phone_heading(seq.q_world_device, rec["window_start"], 200)
    assert np.abs(np.angle(np.exp(1j * (rec["frame_heading"] - want)))).max() < 1e-4
    track = ViewerData([run]).sequences[name].tracks[0]
    assert track.frame == "device" and track.frame_heading is not None
    out = tmp_path / "stream.csv"
    infer_stream(run, ((seq.t[i], seq.gyro[i], seq.acc[i], seq.q_world_device[i]) for i in range(seq.n)), out,
                 "torch", quiet=True)
    rows = list(csv.DictReader(out.open()))
    v = np.array([[float(r["vx"]), float(r["vy"])] for r in rows])
    batch = rec["v_pred"]                                     # the stream's windows are the batch's (the run's stride)
    assert len(v) >= len(batch) > 3
    np.testing.assert_allclose(v[:len(batch)], batch, atol=2e-5)


def test_the_wrapped_model_exports_to_onnx_and_runs_the_same():
    pytest.importorskip("onnxruntime")
    from ckanio.deploy.backends import Backend
    from ckanio.deploy.onnx_export import onnx_bytes
    torch.manual_seed(0)
    m = create_model("ckanio", frame="device", head="polar", **TINY_MODEL).eval()
    b = Backend(m, "onnxruntime", onnx_model=onnx_bytes(m, 200, channels=9))
    x = _windows().float()
    with torch.no_grad():
        torch.testing.assert_close(b(x), m(x), rtol=1e-4, atol=1e-5)
