"""EqNIO's canonical frame (ckanio/models/layers/canonical_frame.py, ckanio/models/canonical.py): every registered
model wrapped, exact O(2) equivariance of the wrapped model (float64 to 1e-9: the construction), whole walks rotated
and mirrored giving trajectories rotated and mirrored to 1e-4 of the path on every exact backend (float32), trained
and untrained; the canonicalisation is EqNIO's cross-product reconstruction; the NLL and covariance rotate."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch

from ckanio.models import create_model
from ckanio.models.layers.canonical_frame import frame_det, o2_features, to_frame
from ckanio.models.registry import list_models, model_info
from ckanio.utils.errors import UsageError
from tests.conftest import TINY_MODEL


def group(theta: float, mirror: bool, dtype=torch.float32) -> torch.Tensor:
    g = torch.tensor([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]], dtype=dtype)
    return g @ torch.tensor([[1.0, 0.0], [0.0, -1.0]], dtype=dtype) if mirror else g


def act(x: torch.Tensor, g: torch.Tensor, kinds) -> torch.Tensor:
    """G on world-frame channel triples (B, 3K, T), written independently of to_frame: vectors by G on x/y, the gyro
    as a pseudo-vector (det G) diag(G, 1) w."""
    det = float(torch.det(g.double()))
    out = x.clone()
    for k, kind in enumerate(kinds):
        out[:, 3 * k:3 * k + 2] = torch.einsum("ij,bjt->bit", g.to(x.dtype), x[:, 3 * k:3 * k + 2])
        if kind == "pseudo":
            out[:, 3 * k:3 * k + 3] *= det
    return out


def _args(name: str) -> dict:
    args = {"in_channels": 6, "out_dim": 2, "window": 200}
    if "rate" in model_info(name).inputs:
        args["rate_hz"] = 200.0
    if name.startswith("ckanio"):
        args.update(TINY_MODEL)
    return args


@pytest.mark.parametrize("name", list_models())
def test_every_registered_model_wraps_and_is_exactly_equivariant(name):
    torch.manual_seed(0)
    m = create_model(name, frame="canonical", **_args(name)).double().eval()
    assert m.recorded_args()["frame"] == "canonical" and m.canonical
    x = torch.randn(3, 3 * len(m.kinds), 200 * getattr(m, "context_windows", 1), dtype=torch.float64)
    x[:, 5] += 9.81
    with torch.no_grad():
        y = m(x)
        for theta, mirror in ((0.4, False), (2.9, False), (1.1, True)):
            g = group(theta, mirror, torch.float64)
            want = torch.cat([y[:, :2] @ g.T, y[:, 2:]], 1)
            torch.testing.assert_close(m(act(x, g, m.kinds)), want, atol=1e-9, rtol=1e-9)
        if hasattr(m, "forward_frames"):
            v = m.forward_frames(x)
            g = group(0.4, True, torch.float64)
            torch.testing.assert_close(m.forward_frames(act(x, g, m.kinds)), torch.einsum("ij,bwj->bwi", g, v),
                                       atol=1e-9, rtol=1e-9)
    assert create_model(name, **_args(name)).__class__.__name__ != "CanonicalFrameModel"   # world: as published


@pytest.mark.parametrize("name", ["ckanio", "ronin-resnet"])
def test_a_pooled_frame_is_exactly_equivariant_and_yaw_augmentation_is_then_a_no_op(name):
    """frame_pool averages the window in time before the frame network (the same for x and y): still exact. And in the
    canonical frame the MSE loss of a batch turned or mirrored about gravity is the loss of the batch itself, with
    the same gradients: the yaw augmentation changes nothing a wrapped model learns (up to float rounding)."""
    torch.manual_seed(0)
    m = create_model(name, frame="canonical", frame_hidden=8, frame_pool=4, **_args(name)).double().eval()
    assert m.recorded_args()["frame_pool"] == 4
    x = torch.randn(4, 6, 200, dtype=torch.float64)
    x[:, 5] += 9.81
    y = torch.randn(4, 2, dtype=torch.float64)
    with torch.no_grad():
        v = m(x)
        for theta, mirror in ((0.7, False), (2.2, True)):
            g = group(theta, mirror, torch.float64)
            torch.testing.assert_close(m(act(x, g, m.kinds)), v @ g.T, atol=1e-9, rtol=1e-9)
    g = group(1.3, False, torch.float64)
    grads = []
    for xb, yb in ((x, y), (act(x, g, m.kinds), y @ g.T)):
        m.zero_grad()
        loss = ((m(xb) - yb) ** 2).mean()
        loss.backward()
        grads.append((loss.item(), torch.cat([p.grad.flatten() for p in m.parameters() if p.grad is not None])))
    assert grads[0][0] == pytest.approx(grads[1][0], rel=1e-9)
    torch.testing.assert_close(grads[0][1], grads[1][1], atol=1e-8, rtol=1e-7)
    with pytest.raises(UsageError, match="frame_pool"):
        create_model(name, frame_pool=4, **_args(name))


def test_the_canonicalisation_is_eqnio_s_cross_product_reconstruction():
    """EqNIO rebuilds the canonical gyro as cross(F v1, F v2) / |v1| from its two true vectors; to_frame's closed form
    det(F) diag(F, 1) w gives the same numbers, for rotations and mirrors alike."""
    torch.manual_seed(1)
    gyro, acc = torch.randn(5, 3, 50, dtype=torch.float64), torch.randn(5, 3, 50, dtype=torch.float64)
    vec, sca = o2_features(gyro, acc)
    w = gyro.transpose(1, 2)
    flip = torch.stack([-w[..., 1], w[..., 0], torch.zeros_like(w[..., 0])], -1)
    v1 = torch.linalg.cross(w, flip, dim=-1)
    v1 = v1 * w.norm(dim=-1, keepdim=True) / v1.norm(dim=-1, keepdim=True)
    v2 = torch.linalg.cross(w, v1, dim=-1)
    v2 = v2 * w.norm(dim=-1, keepdim=True) / v2.norm(dim=-1, keepdim=True)
    torch.testing.assert_close(vec[..., 1], v1[..., :2]) and torch.testing.assert_close(sca[..., 1], v1[..., 2])
    for mirror in (False, True):
        f = group(0.8, mirror, torch.float64).expand(5, 2, 2)
        fv1 = torch.cat([torch.einsum("bij,btj->bti", f, v1[..., :2]), v1[..., 2:]], -1)
        fv2 = torch.cat([torch.einsum("bij,btj->bti", f, v2[..., :2]), v2[..., 2:]], -1)
        eqnio = torch.linalg.cross(fv1, fv2, dim=-1) / v1.norm(dim=-1, keepdim=True)
        ours = to_frame(torch.cat([gyro, acc], 1), f, ("pseudo", "vector"))[:, :3].transpose(1, 2)
        torch.testing.assert_close(ours, eqnio)
        assert float(frame_det(f)[0]) == pytest.approx(-1.0 if mirror else 1.0)


def test_sigma_models_rotate_their_covariance_and_their_nll():
    torch.manual_seed(2)
    m = create_model("tlio", frame="canonical", **_args("tlio")).double().eval()
    x = torch.randn(4, 6, 200, dtype=torch.float64)
    y = torch.randn(4, 2, dtype=torch.float64)
    g = group(1.3, True, torch.float64)
    with torch.no_grad():
        mean, cov = m.forward_with_cov(x)
        mean2, cov2 = m.forward_with_cov(act(x, g, m.kinds))
        torch.testing.assert_close(cov2, g @ cov @ g.T)                      # R Sigma R^T
        torch.testing.assert_close(mean2, mean @ g.T)
        torch.testing.assert_close(m.nll_loss(act(x, g, m.kinds), y @ g.T), m.nll_loss(x, y))
        r = y - mean                                                          # the full-covariance Gaussian NLL
        full = 0.5 * torch.einsum("bi,bij,bj->b", r, torch.linalg.inv(cov), r) + 0.5 * torch.logdet(cov)
        torch.testing.assert_close(m.nll_loss(x, y), full.mean() / 2)
    assert not hasattr(create_model("ronin-resnet", frame="canonical", **_args("ronin-resnet")), "nll_loss")


def _walk_windows(tiny_dataset):
    from ckanio.data.dataset import load_dataset
    from ckanio.data.windows import WindowConfig, WindowSet
    seqs = load_dataset(f"ronin:{tiny_dataset}")[:3]
    return WindowSet(seqs, WindowConfig(stride=20))


def _transformed(ws, g):
    """The same walks under G: every world-frame IMU sample (gyro as a pseudo-vector) and velocity target."""
    out = copy.copy(ws)
    f = torch.from_numpy(ws.features.astype(np.float64)).T[None]
    out.features = act(f, g.double(), ("pseudo", "vector"))[0].T.numpy().astype(np.float32)
    return out


def _trajectories(run, ws):
    from ckanio.eval.integrate import integrate_velocity
    v = np.concatenate([run(x).numpy() for x, _ in ws.batches(256)])
    out = []
    for s in range(len(ws.names)):
        rows = np.flatnonzero(ws.seq_ids == s)
        t = np.arange(ws.offsets[s + 1] - ws.offsets[s]) / 200.0
        _, p = integrate_velocity(t, ws.starts[rows] - ws.offsets[s], ws.cfg.window, v[rows].astype(np.float64),
                                  np.zeros(2))
        out.append(p)
    return out


def _backend(model, name):
    """The model run through one backend; pytest.skip where that backend is not installed here."""
    from ckanio.deploy.backends import Backend
    from ckanio.utils.torch_compile import compiler_missing
    if name == "torch":
        return lambda x: model.eval()(x)
    if name == "inference copy":
        return Backend(model, "torch")
    if name == "compiled":
        if compiler_missing():
            pytest.skip(compiler_missing())
        return Backend(model, "compiled", batch_size=256)
    pytest.importorskip("onnxruntime")
    from ckanio.deploy.onnx_export import onnx_bytes
    return Backend(model, "onnxruntime", onnx_model=onnx_bytes(model, 200))


BACKENDS = ["torch", *(pytest.param(b, marks=pytest.mark.slow) for b in ("inference copy", "compiled", "onnxruntime"))]
"""The default run checks eager torch; the slow run (CI) every other exact backend (int8 is not exact)."""


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["ckanio", "ronin-resnet"])
def test_rotated_and_mirrored_walks_give_rotated_and_mirrored_trajectories(name, backend, tiny_dataset, tmp_path):
    """Untrained and after a short training: each exact backend's trajectories of the transformed walks equal the
    transformed trajectories to 1e-4 of each walk's path length (float32 throughout)."""
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.storage.run_folder import load_model
    torch.manual_seed(0)
    small = {"frame": "canonical", "frame_hidden": 8}                     # the same construction, cheaper
    untrained = create_model(name, **small, **_args(name)).eval()
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model=name,
                           model_args={**small, **(TINY_MODEL if name == "ckanio" else {})},
                           windows=WindowConfig(stride=40), train=TrainConfig(epochs=1, batch_size=64, lr=1e-3,
                                                                              epoch_snapshots=False, health_every=0))
    run_experiment(cfg, tmp_path / "run", quiet=True, validate_only=True)
    trained = load_model(tmp_path / "run", "checkpoint.pt").eval()
    assert trained.canonical and trained.recorded_args()["frame_hidden"] == 8
    ws = _walk_windows(tiny_dataset)
    for label, model in (("untrained", untrained), ("trained", trained)):
        run = _backend(model, backend)
        with torch.no_grad():
            base = _trajectories(run, ws)
            for theta, mirror in ((0.9, False), (4.1, False), (2.2, True)):
                g = group(theta, mirror)
                moved = _trajectories(run, _transformed(ws, g))
                for p, q in zip(base, moved):
                    length = np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
                    err = np.abs(q - p @ g.double().numpy().T).max() / length
                    assert err < 1e-4, (label, backend, theta, mirror, err)


@pytest.mark.slow
def test_a_streamed_walk_turned_about_gravity_streams_the_turned_trajectory(tiny_dataset, tmp_path):
    """The streaming path (raw device-frame IMU + orientation, one sample at a time): the same walk with its
    orientation turned by a yaw streams the same trajectory turned by that yaw, to 1e-4 of its path."""
    import csv

    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.data.dataset import load_dataset
    from ckanio.deploy.infer import infer_stream
    from ckanio.utils.geometry import quat_mul
    run = tmp_path / "run"
    run_experiment(ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio",
                                    model_args={"frame": "canonical", "frame_hidden": 8, **TINY_MODEL},
                                    windows=WindowConfig(stride=40),
                                    train=TrainConfig(epochs=1, batch_size=64, lr=1e-3, epoch_snapshots=False,
                                                      health_every=0)), run, quiet=True, validate_only=True)
    seq = load_dataset(f"ronin:{tiny_dataset}")[0]
    theta = 2.4
    q_yaw = np.array([math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)])

    def stream(turned: bool):
        out = tmp_path / f"traj_{turned}.csv"
        q = quat_mul(np.broadcast_to(q_yaw, seq.q_world_device.shape), seq.q_world_device) if turned \
            else seq.q_world_device
        infer_stream(run, ((seq.t[i], seq.gyro[i], seq.acc[i], q[i]) for i in range(len(seq.t))), out, "torch",
                     quiet=True)
        rows = list(csv.DictReader(out.open()))
        return np.array([[float(r["x"]), float(r["y"])] for r in rows])     # written with 6 decimals

    p, q = stream(False), stream(True)
    g = group(theta, False).double().numpy()
    length = np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
    assert len(p) == len(q) > 10 and length > 0
    assert np.abs(q - (p - p[0]) @ g.T - q[0]).max() < 1e-4 * length + 2e-6


def test_compare_names_the_frame_as_a_configuration_difference(tiny_run):
    from ckanio.storage.run_folder import read_config
    from ckanio.study.identity import method_labels, method_settings
    plain = read_config(tiny_run)
    framed = copy.deepcopy(plain)
    framed["model"]["args"]["frame"] = "canonical"
    labels = method_labels({"a": method_settings(plain), "b": method_settings(framed)})
    assert labels["b"] != labels["a"] and "frame=canonical" in labels["b"], labels
