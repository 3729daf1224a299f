"""A window's bounce against the walker's (round fifteen): the vertical form of the walker's gain
(ckanio/data/walk_amplitude.py, ``--amplitude-axes vertical``) against a sample-by-sample loop and the stream, the
per-window ``bounce`` scaling (ckanio/models/amplitude.py) against numpy, what the two keep together (a burst of
harder bouncing, not the hand's scale, not the horizontal sway), the run plan's refusals, and a run trained with them
end to end (its stream equals its batch, its export says what the input needs)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from ckanio.data.walk_amplitude import FLOOR_M_S2, REF_M_S2, RunningWalkGain, walk_gain, walk_scaled
from ckanio.models.amplitude import normalize_amplitude
from ckanio.utils.geometry import GRAVITY_M_S2
from tests.conftest import TINY_MODEL
from tests.test_walk_amplitude import RATE, gait, streams_as_batch_and_says_so
from workbench.cli import main


def loop_vertical_gain(acc_w: np.ndarray, rate_hz: float, horizon_s: float) -> np.ndarray:
    """The module doc's vertical form one sample at a time: the gate on |d|^2, the RMS over d_z^2."""
    n, m = int(round(horizon_s * rate_hz)), int(round(rate_hz))
    d = acc_w - [0.0, 0.0, GRAVITY_M_S2]
    e, ez = (d ** 2).sum(1), d[:, 2] ** 2
    out = np.empty(len(acc_w))
    for i in range(len(acc_w)):
        total, count = 0.0, 0
        for j in range(max(0, i - n + 1), i + 1):
            if e[max(0, j - m + 1):j + 1].mean() > FLOOR_M_S2 ** 2:
                total, count = total + ez[j], count + 1
        out[i] = REF_M_S2 / np.sqrt((total / count if count else 0.0) + FLOOR_M_S2 ** 2)
    return out


def test_the_vertical_gain_is_its_formula_and_the_stream_computes_the_same():
    rng = np.random.default_rng(3)
    a = np.concatenate([gait(2.0, 1.2, rng), gait(1.5, 0.0, rng), gait(2.0, 3.0, rng)])
    want = loop_vertical_gain(a, RATE, 1.5)
    np.testing.assert_allclose(walk_gain(a, RATE, 1.5, "vertical"), want, rtol=1e-10)
    stream = RunningWalkGain(RATE, 1.5, "vertical")
    np.testing.assert_allclose([stream.push(row) for row in a], want, rtol=1e-9)
    # the gait's x sway is half its bounce: the three axes' gain is lower than the bounce's by about sqrt(1.25)
    ratio = walk_gain(a, RATE, 1.5, "vertical")[-1] / walk_gain(a, RATE, 1.5)[-1]
    assert ratio == pytest.approx(np.sqrt(1.25), rel=0.03)
    with pytest.raises(ValueError, match="amplitude axes"):
        walk_gain(a, RATE, 1.5, "sideways")


def test_the_bounce_scaling_is_its_formula():
    x = torch.randn(5, 6, 300, dtype=torch.float64)
    x[:, 5] += GRAVITY_M_S2
    y = normalize_amplitude(x, bounce=True)
    a = x[:, 3:6].numpy()
    m = a.mean(-1, keepdims=True)
    d = a - m
    r = np.sqrt((d ** 2).mean((1, 2)))
    b = np.sqrt((d[:, 2] ** 2).mean(-1))
    want = m + d * (b / np.sqrt(r ** 2 + FLOOR_M_S2 ** 2))[:, None, None]
    np.testing.assert_allclose(y[:, 3:6].numpy(), want, rtol=1e-12)
    np.testing.assert_array_equal(y[:, :3].numpy(), x[:, :3].numpy())
    # b is the vertical's, r a norm: a turn about z turns the output with the input
    c, s = np.cos(1.1), np.sin(1.1)
    turn = torch.tensor([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=torch.float64)
    xt = x.clone()
    xt[:, 3:6] = torch.einsum("ij,bjt->bit", turn, x[:, 3:6])
    yt = normalize_amplitude(xt, bounce=True)
    np.testing.assert_allclose(yt[:, 3:6].numpy(), torch.einsum("ij,bjt->bit", turn, y[:, 3:6]).numpy(), atol=1e-12)


def window_rms(acc: np.ndarray, start_s: float, length_s: float = 2.0) -> float:
    """The RMS deviation of one window of walker-scaled acc after the per-window bounce scaling."""
    i = int(start_s * RATE)
    w = torch.zeros(1, 6, int(length_s * RATE), dtype=torch.float64)
    w[0, 3:6] = torch.from_numpy(acc[i:i + int(length_s * RATE)].T)
    out = normalize_amplitude(w, bounce=True)[0, 3:6].numpy()
    return float(np.sqrt(((out - out.mean(-1, keepdims=True)) ** 2).mean()))


def test_a_harder_bounce_reads_as_more_whatever_the_hand_and_its_sway():
    rng = np.random.default_rng(4)
    t = np.arange(int(90 * RATE)) / RATE
    amp = np.where((t >= 60) & (t < 64), 1.4, 1.0)
    steady, lively = gait(90, 2.0 * amp, rng), gait(90, 6.0 * amp, rng)     # one gait, two hands
    swaying = gait(90, 2.0 * amp, rng)
    swaying[:, 0] *= np.where((t >= 60) & (t < 64), 0.5, 1.0)      # the sway falls as the bounce rises
    for a in (steady, lively, swaying):
        walked = walk_scaled(a, RATE, 30.0, "vertical")
        before, burst = window_rms(walked, 55.0), window_rms(walked, 61.0)
        # the walk's windows come out near REF times their sway's share, the burst 1.4 times them: the bounce's
        # change is kept whatever the hand's scale, and a fall in the sway does not hide it
        assert 1.3 < burst / before < 1.5, (burst, before)
    walked = [walk_scaled(a, RATE, 30.0, "vertical") for a in (steady, lively)]
    # the threefold hand comes out alike (the floors in the gain and the window keep the steadier 3 % lower: a
    # bounce of 1.4 m/s^2 RMS against 4.2)
    assert window_rms(walked[0], 55.0) == pytest.approx(window_rms(walked[1], 55.0), rel=0.04)
    # the per-window form to REF reads the burst as the walk (ratio 1): what the bounce form is for
    w = torch.zeros(2, 6, 400, dtype=torch.float64)
    for k, s0 in enumerate((55.0, 61.0)):
        w[k, 3:6] = torch.from_numpy(walked[0][int(s0 * RATE):int(s0 * RATE) + 400].T)
    ref = normalize_amplitude(w)[:, 3:6]
    rms = ((ref - ref.mean(-1, keepdim=True)) ** 2).mean((1, 2)).sqrt()
    assert float(rms[1] / rms[0]) == pytest.approx(1.0, abs=0.03)      # but for its floor


def test_train_refuses_the_bounce_without_its_input(tiny_dataset, tmp_path, capsys):
    for bad, why in ((["--model-args", "amplitude", "bounce"], "needs --amplitude-horizon-s T --amplitude-axes"),
                     (["--model-args", "amplitude", "bounce", "--amplitude-horizon-s", "30"],
                      "--amplitude-axes vertical"),
                     (["--amplitude-axes", "vertical"], "it needs --amplitude-horizon-s"),
                     (["--amplitude-horizon-s", "30", "--amplitude-axes", "sideways"], "must be one of all, vertical")):
        out = tmp_path / "run"
        assert main(["train", "--data", f"ronin:{tiny_dataset}", "--model", "ckanio", *bad, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert why in err and len(err.strip().splitlines()) == 1, err
        assert not out.exists()


def test_a_run_trained_on_the_bounce_streams_as_its_batch(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.data.dataset import load_dataset
    from ckanio.data.windows import WindowSet
    from ckanio.storage.run_folder import read_predictions
    run = tmp_path / "run"
    windows = WindowConfig(stride=20, amplitude_horizon_s=5.0, amplitude_axes="vertical")
    run_experiment(ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio",
                                    model_args={**TINY_MODEL, "amplitude": "bounce"}, windows=windows,
                                    train=TrainConfig(epochs=1, lr=1e-3, batch_size=64, windows_per_epoch=256)),
                   run, quiet=True)
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["windows"]["amplitude_axes"] == "vertical" and cfg["model"]["args"]["amplitude"] == "bounce"
    name = next(iter(read_predictions(run)))
    seq = load_dataset(f"ronin:{tiny_dataset}", names=[name])[0]
    every, bounce = (WindowSet([seq], WindowConfig(stride=20, amplitude_horizon_s=5.0, amplitude_axes=ax))
                     for ax in ("all", "vertical"))
    np.testing.assert_array_equal(every.features[:, :3], bounce.features[:, :3])
    assert np.abs(every.features[:, 3:6] - bounce.features[:, 3:6]).max() > 1e-3   # the axes change the input
    streams_as_batch_and_says_so(run, seq, tmp_path,
                                 "the walker's own bounce (vertical RMS) over the last 5 s taken out")
