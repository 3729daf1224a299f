"""The amplitude-normalised input (ckanio/models/amplitude.py): the map against an independent numpy form, what it keeps
and takes out, its commuting with rotations about z, every registered network wrapped (its methods all take the
normalised input), the canonical frame inside it still exactly equivariant, CKANIO's shared prefix off, and a run
trained through the pipeline that records and rebuilds it. Also CKANIO's sigma head (ckanio-sigma) under the NLL."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from ckanio.models import create_model
from ckanio.models.amplitude import FLOOR_M_S2, REF_M_S2, AmplitudeNormalizedModel, normalize_amplitude
from ckanio.models.registry import list_models
from ckanio.utils.errors import UsageError
from tests.conftest import TINY_MODEL
from tests.test_canonical_frame import _args, act, group

NETWORKS = [m for m in list_models() if m != "pdr"]


def _windows(b: int = 4, c: int = 6, length: int = 200, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(b, c, length, generator=g, dtype=torch.float64)
    x[:, 3:6] *= torch.tensor([2.0, 0.5, 1.2, 3.0][:b], dtype=torch.float64)[:, None, None]  # windows of other sizes
    x[:, 5] += 9.81
    return x


def test_the_map_is_the_documented_formula():
    x = _windows()
    got = normalize_amplitude(x).numpy()
    for b in range(x.shape[0]):
        a = x[b, 3:6].numpy()
        m = a.mean(axis=1, keepdims=True)
        r = math.sqrt(((a - m) ** 2).sum() / a.size)
        want = m + (a - m) * REF_M_S2 / math.sqrt(r * r + FLOOR_M_S2 ** 2)
        np.testing.assert_allclose(got[b, 3:6], want, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(got[b, :3], x[b, :3].numpy())      # the gyro as it came
    extra = _windows(c=9)                                                 # a device axis (channels 6:9) as it came
    np.testing.assert_array_equal(normalize_amplitude(extra)[:, 6:].numpy(), extra[:, 6:].numpy())


def test_the_step_amplitude_is_taken_out_and_stops_stay_stops():
    x = _windows()
    louder = x.clone()
    m = x[:, 3:6].mean(-1, keepdim=True)
    louder[:, 3:6] = m + 2.5 * (x[:, 3:6] - m)                            # the same gait, 2.5x the amplitude
    exact = normalize_amplitude(x, floor=0.0), normalize_amplitude(louder, floor=0.0)
    torch.testing.assert_close(exact[0], exact[1], rtol=1e-12, atol=1e-12)
    def rms(o):
        return (o[:, 3:6] - o[:, 3:6].mean(-1, keepdim=True)).pow(2).mean((1, 2)).sqrt()
    above = rms(x) >= 1.0                                                # the floor leaves under 5 % above 1 m/s^2
    assert above.sum() == 3
    out = rms(normalize_amplitude(x)), rms(normalize_amplitude(louder))
    assert torch.all(out[0][above] > 0.95 * REF_M_S2) and torch.all(out[1] > 0.95 * REF_M_S2)
    assert torch.all(out[0] <= REF_M_S2) and torch.all(out[1] <= REF_M_S2)
    still = torch.zeros(1, 6, 200, dtype=torch.float64)
    still[:, 5] = 9.81
    still[:, 3:6] += 0.03 * torch.randn(1, 3, 200, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    out = normalize_amplitude(still)[:, 3:6]
    r = (out - out.mean(-1, keepdim=True)).pow(2).mean().sqrt()
    assert r < 0.2 * REF_M_S2                                             # noise stays far below a step
    torch.testing.assert_close(out.mean(-1), still[:, 3:6].mean(-1))   # gravity kept


def test_the_map_commutes_with_rotations_and_mirrors_about_z():
    x = _windows()
    kinds = ("pseudo", "vector")
    for theta, mirror in ((0.7, False), (2.3, True)):
        g = group(theta, mirror, torch.float64)
        torch.testing.assert_close(normalize_amplitude(act(x, g, kinds)), act(normalize_amplitude(x), g, kinds),
                                   rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", NETWORKS)
def test_every_network_wrapped_reads_the_normalised_input(name):
    torch.manual_seed(0)
    m = create_model(name, amplitude="normalized", **_args(name)).double().eval()
    assert isinstance(m, AmplitudeNormalizedModel) and m.recorded_args()["amplitude"] == "normalized"
    x = _windows(b=3)
    x = x.repeat(1, 1, getattr(m, "context_windows", 1))
    with torch.no_grad():
        torch.testing.assert_close(m(x), m.inner(normalize_amplitude(x)), rtol=0, atol=0)
        if hasattr(m.inner, "forward_with_sigma"):
            for a, b in zip(m.forward_with_sigma(x), m.inner.forward_with_sigma(normalize_amplitude(x))):
                torch.testing.assert_close(a, b, rtol=0, atol=0)
        if hasattr(m.inner, "forward_frames"):
            torch.testing.assert_close(m.forward_frames(x), m.inner.forward_frames(normalize_amplitude(x)))
    assert hasattr(m, "forward_with_sigma") == hasattr(m.inner, "forward_with_sigma")


def test_the_frame_inside_stays_exactly_equivariant_and_the_prefix_is_not_shared():
    from ckanio.deploy.backends import Backend
    from ckanio.deploy.shared_prefix import plan_prefix
    torch.manual_seed(0)
    m = create_model("ckanio", amplitude="normalized", frame="canonical", frame_hidden=8, **_args("ckanio"))
    m = m.double().eval()
    assert m.canonical and m.recorded_args()["frame"] == "canonical"
    x = _windows(b=3)
    with torch.no_grad():
        y, f = m.forward_with_frame(x)
        torch.testing.assert_close(f, m.inner.frame(normalize_amplitude(x)))
        g = group(1.3, True, torch.float64)
        torch.testing.assert_close(m(act(x, g, ("pseudo", "vector"))), y @ g.T, rtol=1e-9, atol=1e-9)
    for amplitude, shared in (("raw", True), ("normalized", False)):
        model = create_model("ckanio", amplitude=amplitude, **_args("ckanio")).eval()
        copy = Backend(model, "torch").model                              # the inference copy keeps the wrapper
        assert (plan_prefix(copy, 200, 10) is not None) == shared
        with torch.no_grad():
            torch.testing.assert_close(copy(x.float()), model(x.float()), rtol=1e-4, atol=1e-5)


def test_bad_amplitude_arguments_are_refused():
    with pytest.raises(UsageError, match="amplitude must be raw, normalized or bounce"):
        create_model("ckanio", amplitude="loud", **_args("ckanio"))
    with pytest.raises(UsageError, match="pdr"):
        create_model("pdr", amplitude="normalized")


def test_a_run_trains_records_and_rebuilds_the_wrapper(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.storage.run_folder import load_model, read_config
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio",
                           model_args={"amplitude": "normalized", **TINY_MODEL}, windows=WindowConfig(stride=40),
                           train=TrainConfig(epochs=1, batch_size=64, lr=1e-3, epoch_snapshots=False, health_every=0))
    run_experiment(cfg, tmp_path / "run", quiet=True)
    assert read_config(tmp_path / "run")["model"]["args"]["amplitude"] == "normalized"
    model = load_model(tmp_path / "run", "checkpoint.pt").eval()
    assert isinstance(model, AmplitudeNormalizedModel)
    assert (tmp_path / "run" / "metrics.json").exists()


def test_ckanio_sigma_trains_under_the_nll_and_its_mean_is_ckanio_s_forward(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.storage.run_folder import load_model, read_history
    m = create_model("ckanio-sigma", **TINY_MODEL).eval()
    x = _windows(b=3).float()
    with torch.no_grad():
        mean, log_sigma = m.forward_with_sigma(x)
        torch.testing.assert_close(m(x), mean)
    assert log_sigma.shape == mean.shape and (log_sigma.abs() <= 5).all()
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio-sigma", model_args=dict(TINY_MODEL),
                           windows=WindowConfig(stride=40),
                           train=TrainConfig(epochs=2, batch_size=64, lr=1e-3, loss="nll", epoch_snapshots=False,
                                             health_every=0))
    run_experiment(cfg, tmp_path / "run", quiet=True, validate_only=True)
    hist = read_history(tmp_path / "run")
    assert len(hist) == 2 and all(math.isfinite(r["train_loss"]) for r in hist)
    trained = load_model(tmp_path / "run", "checkpoint.pt")
    assert not torch.equal(trained.log_sigma_head.weight, m.log_sigma_head.weight)  # the NLL trained the sigma output
    with pytest.raises(UsageError, match="ckanio-sigma has a sigma output"):
        run_experiment(ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args=dict(TINY_MODEL),
                                        train=TrainConfig(epochs=1, loss="nll")), tmp_path / "plain", quiet=True)
