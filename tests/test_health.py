"""Training health (ckanio/explain/health.py): every figure against a hand computation on a tiny network, the record
a run writes, its verdicts, resume, and the views that show it (recording, analyze, train's last lines)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn as nn

from ckanio.explain.health import HEALTH, HealthRecorder, health_layers, read_health, verdicts
from ckanio.models.layers.chebykan import ChebyKANConv1d


class Tiny(nn.Module):
    """x (B, 1, L) -> KAN(1 -> 2, k 3, degree 2) -> BN -> mean -> Linear(2 -> 1)."""

    def __init__(self) -> None:
        super().__init__()
        self.kan = ChebyKANConv1d(1, 2, kernel_size=3, stride=1, degree=2)
        self.bn = nn.BatchNorm1d(2)
        self.head = nn.Linear(2, 1)

    def forward(self, x):
        return self.head(self.bn(self.kan(x)).mean(-1))


def _cheb(u, n):
    """T_0..T_n(u) by their closed forms (not the layer's code): cos(i arccos u)."""
    return np.stack([np.cos(i * np.arccos(np.clip(u, -1, 1))) for i in range(n + 1)])


def test_every_figure_against_a_hand_computation():
    torch.manual_seed(0)
    model = Tiny()
    x = torch.randn(4, 1, 16) * 3.0       # wide inputs, so that some tanh saturate
    y = torch.randn(4, 1)
    rec = HealthRecorder(model, every=1)
    assert [n for n, _ in rec.layers] == ["kan", "bn", "head"] and rec.kinds == ["kan", "batchnorm", "linear"]
    opt = torch.optim.SGD(model.parameters(), lr=0.1)
    w_before = {n: p.detach().clone() for n, p in model.named_parameters()}
    rec.arm(1, model, y)
    out = model(x)
    loss = ((out - y) ** 2).mean()
    opt.zero_grad()
    loss.backward()
    grads = {n: p.grad.detach().clone() for n, p in model.named_parameters()}
    rec.after_backward()
    opt.step()
    rec.after_step(loss, 0.1)
    row = rec.rows[0]

    xn = x.numpy()[:, 0]                                            # (B, L)
    u = np.tanh(xn)
    assert row["saturation"][0] == pytest.approx(np.mean(np.abs(u) > 0.99))
    assert row["clipped"][0] == pytest.approx(np.mean(np.abs(u) > 1 - 1e-6))
    assert 0 < row["saturation"][0] < 1 and np.isnan(row["saturation"][1])
    # order energy: output of order i alone, y_i[b, o, l] = sum_k W[o, 0, i, k] T_i(u[b, l + k - 1]) (zero padded)
    w = w_before["kan.weight"].numpy().reshape(2, 1, 3, 3)          # (C_out, C_in, n+1, k)
    t = _cheb(u, 2)                                                 # (3, B, L)
    tp = np.pad(t, ((0, 0), (0, 0), (1, 1)))
    energy = np.zeros(3)
    for i in range(3):
        for o in range(2):
            yi = sum(w[o, 0, i, k] * tp[i, :, k:k + 16] for k in range(3))
            energy[i] += (yi ** 2).sum()
    assert row["order_energy"][0] == pytest.approx(energy / energy.sum(), rel=1e-4)
    # activations: the KAN layer's output is an independent convolution of the closed-form basis
    y_kan = np.stack([sum(w[o, 0, i, k] * tp[i, :, k:k + 16] for i in range(3) for k in range(3)) for o in range(2)], 1)
    assert row["act_mean"][0] == pytest.approx(y_kan.mean(), abs=1e-5)
    assert row["act_std"][0] == pytest.approx(y_kan.std(ddof=1), rel=1e-4)
    # gradient norms per layer and the update ratio of plain SGD: ||lr g|| / ||w||
    for i, names in enumerate((["kan.weight"], ["bn.weight", "bn.bias"], ["head.weight", "head.bias"])):
        g = math.sqrt(sum(float((grads[n] ** 2).sum()) for n in names))
        wn = math.sqrt(sum(float((w_before[n] ** 2).sum()) for n in names))
        assert row["grad_norm"][i] == pytest.approx(g, rel=1e-5)
        assert row["update_ratio"][i] == pytest.approx(0.1 * g / wn, rel=1e-4)
    assert row["loss"] == pytest.approx(loss.item()) and row["lr"] == 0.1
    assert row["out_std"] == pytest.approx(out.detach().std().item()) and row["target_std"] == pytest.approx(y.std().item())
    assert not any(m._forward_hooks for _, m in rec.layers)          # hooks removed after the step


def test_eksa_is_one_layer_and_every_ckanio_layer_is_followed():
    from ckanio.models import create_model
    model = create_model("ckanio", channels=[8, 16, 16], head_hidden=32)
    names = [n for n, _ in health_layers(model)]
    assert "eksa" in names and not any(n.startswith("eksa.") for n in names)
    assert {"stem.0", "stem.1", "resckan.0.kan1", "resckan.0.bn2", "resckan.1.shortcut.0", "head.1", "head.4"} <= set(names)


def _planted(**over) -> dict:
    s, n = 4, 3
    h = {"step": np.array([25, 50, 75, 100]), "loss": np.ones(s), "lr": np.full(s, 1e-3), "every": 25,
         "layers": ["stem.0", "stem.1", "head.1"], "kinds": ["kan", "batchnorm", "linear"],
         "grad_norm": np.ones((s, n)), "update_ratio": np.full((s, n), 1e-3), "act_mean": np.zeros((s, n)),
         "act_std": np.ones((s, n)), "saturation": np.array([[0.02, np.nan, np.nan]] * s),
         "clipped": np.array([[0.0, np.nan, np.nan]] * s),
         "order_energy": np.array([[[0.3, 0.7], [np.nan, np.nan], [np.nan, np.nan]]] * s),
         "out_std": np.full(s, 0.8), "target_std": np.ones(s)}
    h.update(over)
    return h


def test_verdicts_name_the_layer_the_figure_and_the_step():
    assert verdicts(_planted()) == ["training health: no warning over 4 records (steps 25-100)"]
    sat = _planted()["saturation"].copy()
    sat[-1, 0] = 0.41
    assert verdicts(_planted(saturation=sat)) == [
        "stem.0: 41% of tanh inputs saturated (|tanh x| > 0.99) at step 100"]
    ur = np.full((4, 3), 1e-3)
    ur[:, 2] = 3e-6
    assert verdicts(_planted(update_ratio=ur)) == ["head.1: weights barely move (update/weight 3.0e-06, rule of thumb ~1e-3)"]
    ur[:, 2], ur[:, 1] = 1e-3, 0.5                    # a BatchNorm scale moving by half itself: no verdict
    assert verdicts(_planted(update_ratio=ur)) == verdicts(_planted())
    oe = _planted()["order_energy"].copy()
    oe[-1, 0] = [0.95, 0.05]
    assert "stem.0: 95% of its output energy in T_0" in verdicts(_planted(order_energy=oe))[0]
    g = np.ones((4, 3))
    g[-1, 0] = 1e-6
    assert verdicts(_planted(grad_norm=g))[0].startswith("gradient norms span 1e+06 at step 100 (stem.0 1.0e-06")
    assert verdicts(None)[0].startswith("training health: no record")
    shrunk = verdicts(_planted(out_std=np.array([0.8, 0.5, 0.2, 0.12])))
    assert shrunk == ["output: its spread is 12% of the targets' at step 100 (std 0.12 against 1.00): the model still "
                      "predicts close to the mean (a starting plateau)"]


def test_a_run_records_health_every_n_steps_and_resumes(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from tests.conftest import TINY_MODEL
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args=dict(TINY_MODEL),
                           windows=WindowConfig(stride=40),
                           train=TrainConfig(epochs=2, lr=1e-3, batch_size=64, health_every=2, epoch_snapshots=False))
    run = tmp_path / "run"
    run_experiment(cfg, run, quiet=True, validate_only=True)
    h = read_health(run)
    spe = h["steps_per_epoch"]
    assert spe > 2 and list(h["step"]) == list(range(2, 2 * spe + 1, 2))
    assert h["layers"][0] == "input_norm" or h["layers"][0].startswith("stem")
    kan = [i for i, k in enumerate(h["kinds"]) if k == "kan"]
    assert np.isfinite(h["saturation"][:, kan]).all() and np.isnan(np.delete(h["saturation"], kan, 1)).all()
    assert np.allclose(np.nansum(h["order_energy"][:, kan], -1), 1, atol=1e-5)
    assert (h["update_ratio"][:, kan] > 0).all() and (h["grad_norm"][:, kan] > 0).all()
    # a resumed run keeps the rows of the steps before its resumed epoch (the trainer appends the rest again)
    from ckanio.models import create_model
    again = HealthRecorder(create_model("ckanio", **TINY_MODEL), 2, run, spe)
    again.resume(spe + 1)
    assert [r["step"] for r in again.rows] == [s for s in h["step"] if s <= spe]
    assert np.allclose(np.stack([r["grad_norm"] for r in again.rows]), h["grad_norm"][h["step"] <= spe])


def test_health_every_zero_writes_no_record(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from tests.conftest import TINY_MODEL
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args=dict(TINY_MODEL),
                           windows=WindowConfig(stride=80),
                           train=TrainConfig(epochs=1, batch_size=64, health_every=0, epoch_snapshots=False))
    run_experiment(cfg, tmp_path / "run", quiet=True, validate_only=True)
    assert not (tmp_path / "run" / HEALTH).exists() and read_health(tmp_path / "run") is None


def test_train_ends_with_the_verdicts(tiny_run):
    from workbench.cli.train import health_lines
    lines = health_lines(tiny_run).strip().splitlines()
    assert lines[0] == "training health (RUN/health.h5):" and lines[1:] == [f"  {v}" for v in verdicts(read_health(tiny_run))]
