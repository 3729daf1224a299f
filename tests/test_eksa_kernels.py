"""Each EKSA kernel against an independent O(L^2) computation written out here, the degeneracy
diagnostic on planted maps, and the kernels inside a run (diagnostic in metrics.json, viewer label)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from ckanio.explain import attention_stats
from ckanio.models.layers.eksa import EKSA
from ckanio.models.layers.eksa_kernels import (
    KERNELS,
    essa_attention,
    exact_attention,
    mean_attention,
    taylor_attention,
    taylor_features,
)


def rand(*shape, seed=0):
    return torch.randn(*shape, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)


def test_essa_matches_the_cited_code_written_out():
    q, k, v = rand(2, 9, 5, seed=1), rand(2, 9, 5, seed=2), rand(2, 9, 5, seed=3)
    got = essa_attention(q, k, v).numpy()
    Q, K, V = q.numpy(), k.numpy(), v.numpy()
    for b in range(2):
        qc = Q[b] - Q[b].mean(1, keepdims=True)
        kc = K[b] - K[b].mean(1, keepdims=True)
        q2 = qc**2 / ((qc**2).sum(1, keepdims=True) + 1e-7)
        q2 = q2 / np.linalg.norm(q2, axis=1, keepdims=True)          # over channels
        k2 = kc**2 / ((kc**2).sum(1, keepdims=True) + 1e-7)
        k2 = k2 / np.linalg.norm(k2, axis=0, keepdims=True)          # over tokens
        n = Q.shape[1]
        want = V[b].copy()
        for i in range(n):                                           # the quadratic form, token by token
            for j in range(n):
                want[i] += (q2[i] @ k2[j]) / math.sqrt(n) * V[b][j]
        np.testing.assert_allclose(got[b], want, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("order", [1, 2, 3])
def test_taylor_features_give_exactly_the_truncated_series(order):
    q, k = rand(1, 7, 4, seed=4), rand(1, 6, 4, seed=5)
    inner = (taylor_features(q, order) @ taylor_features(k, order).transpose(-2, -1))[0].numpy()
    for i in range(7):
        for j in range(6):
            rho = np.corrcoef(q[0, i].numpy(), k[0, j].numpy())[0, 1]
            series = sum(rho ** (2 * n) / math.factorial(n) for n in range(order + 1))
            assert inner[i, j] == pytest.approx(series, abs=1e-5)


def test_taylor_attention_is_the_row_normalised_quadratic_form():
    q, k, v = rand(2, 8, 3, seed=6), rand(2, 8, 3, seed=7), rand(2, 8, 3, seed=8)
    def norm(x):  # centred, L2-normalised with the module's EPS = 1e-6 in the denominator
        xc = x.numpy() - x.numpy().mean(-1, keepdims=True)
        return xc / (np.linalg.norm(xc, axis=-1, keepdims=True) + 1e-6)
    rho2 = np.einsum("bic,bjc->bij", norm(q), norm(k)) ** 2
    w = 1 + rho2 + rho2**2 / 2
    want = (w / w.sum(-1, keepdims=True)) @ v.numpy()
    for form in ("features", "dual", "auto"):  # both evaluations of the kernel give the same output
        np.testing.assert_allclose(taylor_attention(q, k, v, 2, form).numpy(), want, rtol=1e-9)


def test_taylor_auto_form_picks_the_cheaper_evaluation():
    from ckanio.models.layers.eksa_kernels import taylor_feature_count
    assert taylor_feature_count(8, 2) == 4161 and taylor_feature_count(3, 1) == 10
    # CKANIO's L = 25 with d = 8: the dual form; L = 16384 with d = 2 (D = 21): the feature map
    assert 25 * 25 <= taylor_feature_count(8, 2) * 50 and not 16384**2 <= taylor_feature_count(2, 2) * 2 * 16384


def test_exact_and_mean():
    q, k, v = rand(1, 6, 4, seed=9), rand(1, 6, 4, seed=10), rand(1, 6, 4, seed=11)
    w = np.exp(np.array([[np.corrcoef(q[0, i], k[0, j])[0, 1] ** 2 for j in range(6)] for i in range(6)]))
    np.testing.assert_allclose(exact_attention(q, k, v)[0].numpy(), (w / w.sum(1, keepdims=True)) @ v[0].numpy(),
                               rtol=1e-4)  # numpy's Pearson has no EPS = 1e-6 in the norm
    np.testing.assert_allclose(mean_attention(v)[0].numpy(), np.tile(v[0].numpy().mean(0), (6, 1)))


@pytest.mark.parametrize("kernel", KERNELS)
def test_every_kernel_in_the_module_with_row_stochastic_maps(kernel):
    torch.manual_seed(0)
    m = EKSA(16, kernel=kernel, taylor_dim=4).double()
    x = rand(2, 25, 16, seed=12)
    y = m(x)
    assert y.shape == x.shape and torch.isfinite(y).all()
    a, exact = m.maps(x)
    torch.testing.assert_close(a.sum(-1), torch.ones(2, 25, dtype=torch.float64))
    assert (a >= 0).all() and exact.shape == a.shape


def test_bad_kernel_is_refused_naming_the_choices():
    with pytest.raises(ValueError, match="eksa_kernel must be one of paper, essa, taylor, exact, mean; got 'softmax'"):
        EKSA(8, kernel="softmax")


def test_degeneracy_diagnostic_on_planted_maps():
    L = 10
    uniform = np.full((3, L, L), 1 / L)
    s = attention_stats.summarize(uniform)
    assert s["entropy_mean"] == pytest.approx(1) and s["spread_mean"] == pytest.approx(1) and s["tv_mean"] < 1e-12
    assert s["uniform"] and attention_stats.label(s).startswith("uniform: this attention averages")
    onehot = np.tile(np.eye(L), (3, 1, 1)) * (1 - 1e-9) + 1e-9 / L
    s = attention_stats.summarize(onehot)
    assert s["entropy_max"] < 0.01 and s["tv_min"] == pytest.approx(1 - 1 / L, abs=1e-6) and not s["uniform"]
    assert attention_stats.label(s).startswith("attends")
    rng = np.random.default_rng(0)
    p = rng.dirichlet(np.ones(L), size=(2, L))
    r = attention_stats.row_stats(p)
    want = -(p * np.log(p)).sum(-1) / np.log(L)
    np.testing.assert_allclose(r["entropy"], want)
    np.testing.assert_allclose(r["spread"], p.max(-1) / p.min(-1))


def test_paper_kernel_is_uniform_and_essa_is_not_on_random_inputs():
    """The issue's measurement: rows of the literal map vary by ~1.0003, ESSA's by ~3.7 (N=200, C=64)."""
    torch.manual_seed(0)
    x = torch.randn(1, 200, 64)
    paper = attention_stats.summarize(EKSA(64, kernel="paper").maps(x)[0].numpy())
    essa = attention_stats.summarize(EKSA(64, kernel="essa").maps(x)[0].numpy())
    assert paper["uniform"] and paper["spread_mean"] < 1.01
    assert not essa["uniform"] and essa["spread_mean"] > 2


def test_metrics_and_eval_report_the_diagnostic(tiny_run, capsys):
    import json

    from workbench.cli import main
    m = json.loads((tiny_run / "metrics.json").read_text())
    assert m["eksa"]["kernel"] == "paper" and 0 < m["eksa"]["windows"] <= 200
    assert main(["eval", str(tiny_run), "--quiet"]) == 0
    assert "EKSA (paper) over" in capsys.readouterr().out


def test_bad_eksa_kernel_refused_before_anything_is_written(tiny_dataset, tmp_path, capsys):
    from workbench.cli import main
    rc = main(["train", "--data", f"ronin:{tiny_dataset}", "--out", str(tmp_path / "r"), "--model-args",
               "eksa_kernel", "softmax", "--quiet"])
    assert rc == 2 and "eksa_kernel must be one of paper, essa, taylor, exact, mean" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


@pytest.fixture(scope="module")
def essa_run(tiny_dataset, tmp_path_factory):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    run = tmp_path_factory.mktemp("runs") / "essa"
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio",
                           model_args={"channels": [8, 16, 16], "head_hidden": 32, "eksa_kernel": "essa"},
                           windows=WindowConfig(stride=20), train=TrainConfig(epochs=2, lr=1e-3, batch_size=64))
    run_experiment(cfg, run, quiet=True)
    return run


def test_viewer_labels_a_paper_run_uniform_and_shows_an_essa_map_that_is_not(tiny_run, essa_run):
    import viser

    from workbench.viewer.data import ViewerData
    from workbench.viewer.session import WorkbenchSession
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        paper = WorkbenchSession(ViewerData([tiny_run]), server.gui, server.scene)
        paper.set_time(3.0)
        assert "uniform: this attention averages" in paper.eksa_md.content
        assert "uniform: averages" in paper.eksa_plot.figure.layout.annotations[0].text
        paper.close()
        essa = WorkbenchSession(ViewerData([essa_run]), server.gui, server.scene)
        entropies = []
        for t in np.linspace(1.0, 18.0, 6):
            essa.set_time(float(t))
            a = np.asarray(essa.eksa_plot.figure.data[0].z)
            entropies.append(attention_stats.summarize(a)["entropy_mean"])
        assert "EKSA (essa)" in essa.eksa_md.content and min(entropies) < 0.99, entropies
        essa.close()
    finally:
        server.stop()
