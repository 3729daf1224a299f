"""The walker's own amplitude taken out (ckanio/data/walk_amplitude.py, ``--amplitude-horizon-s``): the gain against
a sample-by-sample loop of its formula, the stream's recursion against the batch, what it keeps and takes out, and a
run trained with it end to end (its stream equals its batch)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ckanio.data.walk_amplitude import (
    FLOOR_M_S2,
    REF_M_S2,
    RunningWalkGain,
    horizon_samples,
    walk_gain,
    walk_scaled,
)
from ckanio.utils.geometry import GRAVITY_M_S2
from tests.conftest import TINY_MODEL
from workbench.cli import main

RATE = 200.0


def gait(seconds: float, amp: np.ndarray | float, rng: np.random.Generator, step_hz: float = 1.8) -> np.ndarray:
    """(N, 3) world-frame specific force of a walk: g up plus a step oscillation of amplitude ``amp`` (per sample or
    one) on z and half of it on x, with a little noise."""
    t = np.arange(int(seconds * RATE)) / RATE
    amp = np.broadcast_to(np.asarray(amp, float), t.shape)
    a = np.zeros((len(t), 3))
    a[:, 2] = GRAVITY_M_S2 + amp * np.sin(2 * np.pi * step_hz * t)
    a[:, 0] = 0.5 * amp * np.cos(2 * np.pi * step_hz * t)
    return a + rng.normal(0, 0.03, a.shape)


def loop_gain(acc_w: np.ndarray, rate_hz: float, horizon_s: float) -> np.ndarray:
    """The module doc's formula, one sample at a time, written apart from walk_gain."""
    n, m = int(round(horizon_s * rate_hz)), int(round(rate_hz))
    e = [float((a - [0.0, 0.0, GRAVITY_M_S2]) @ (a - [0.0, 0.0, GRAVITY_M_S2])) for a in acc_w]
    walking = [sum(e[max(0, i - m + 1):i + 1]) / len(e[max(0, i - m + 1):i + 1]) > FLOOR_M_S2 ** 2
               for i in range(len(e))]
    out = np.empty(len(acc_w))
    for i in range(len(acc_w)):
        total, count = 0.0, 0
        for j in range(max(0, i - n + 1), i + 1):
            if walking[j]:
                total, count = total + e[j], count + 1
        r2 = total / count if count else 0.0
        out[i] = REF_M_S2 / np.sqrt(r2 + FLOOR_M_S2 ** 2)
    return out


def test_gain_is_its_formula_and_the_stream_computes_the_same():
    rng = np.random.default_rng(0)
    a = np.concatenate([gait(2.0, 1.2, rng), gait(1.5, 0.0, rng), gait(2.0, 3.0, rng)])  # walk, stand, walk harder
    want = loop_gain(a, RATE, 1.5)
    np.testing.assert_allclose(walk_gain(a, RATE, 1.5), want, rtol=1e-10)
    stream = RunningWalkGain(RATE, 1.5)
    np.testing.assert_allclose([stream.push(row) for row in a], want, rtol=1e-9)
    assert walk_gain(a[:1] * 0 + [0, 0, GRAVITY_M_S2], RATE, 1.0)[0] == pytest.approx(REF_M_S2 / FLOOR_M_S2)


def test_the_walkers_scale_goes_and_their_changes_stay():
    rng = np.random.default_rng(1)
    amp = np.where((np.arange(int(100 * RATE)) / RATE >= 60) & (np.arange(int(100 * RATE)) / RATE < 65), 1.5, 1.0)
    steady, lively = gait(100, 2.0 * amp, rng), gait(100, 6.0 * amp, rng)   # one gait, two hands
    out = [walk_scaled(a, RATE, 30.0) for a in (steady, lively)]
    dev = [np.linalg.norm(o - [0, 0, GRAVITY_M_S2], axis=1) for o in out]
    t = np.arange(len(steady)) / RATE
    before, burst = (t >= 50) & (t < 60), (t >= 60) & (t < 65)
    rms = [[float(np.sqrt(np.mean(d[m] ** 2))) for m in (before, burst)] for d in dev]
    # the hands' threefold scale is gone: both walks come out at one amplitude, near REF (the floor in k keeps the
    # steadier one 2 % lower: r 1.6 m/s^2 against 4.7)
    assert rms[1][0] == pytest.approx(rms[0][0], rel=0.03) and rms[0][0] == pytest.approx(REF_M_S2, rel=0.1)
    # a 5-s burst of longer steps inside the 30-s horizon stays about 1.5 times the walk before it, on both
    for r in rms:
        assert 1.35 < r[1] / r[0] < 1.55
    # the per-window form (ckanio/models/amplitude.py) would give the burst the walk's amplitude: ratio 1


def test_standing_holds_the_gain_and_a_turn_about_z_changes_nothing():
    rng = np.random.default_rng(2)
    a = np.concatenate([gait(20, 2.0, rng), gait(20, 0.0, rng), gait(5, 2.0, rng)])
    k = walk_gain(a, RATE, 30.0)
    t = np.arange(len(a)) / RATE
    # standing samples do not count: the gain after 20 s of standing is the walking one (a 30-s horizon), but for
    # the stop's first second, which the 1-s gate still calls walking (about 4 % here)
    assert k[(t > 39) & (t < 40)].max() == pytest.approx(k[(t > 19.5) & (t < 20)].mean(), rel=0.06)
    assert k[(t > 39) & (t < 40)].max() < 0.5 * REF_M_S2 / FLOOR_M_S2   # a gain that forgot the walk: about 4.9
    c, s = np.cos(0.7), np.sin(0.7)
    turned = a @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(walk_gain(turned, RATE, 30.0), k, rtol=1e-9)
    with pytest.raises(ValueError, match="positive number of seconds"):
        horizon_samples(0.0, RATE)


def test_train_refuses_a_bad_horizon(tiny_dataset, tmp_path, capsys):
    for bad, why in ((["--amplitude-horizon-s", "-3"], "must be a positive number"),
                     (["--amplitude-horizon-s", "30", "--rate-hz", "None"], "needs one sample rate")):
        out = tmp_path / "run"
        assert main(["train", "--data", f"ronin:{tiny_dataset}", *bad, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert why in err and len(err.strip().splitlines()) == 1
        assert not out.exists()


def test_a_run_trained_on_it_streams_as_its_batch(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.data.dataset import load_dataset
    from ckanio.data.windows import WindowSet
    from ckanio.storage.run_folder import read_predictions
    run = tmp_path / "run"
    windows = WindowConfig(stride=20, amplitude_horizon_s=5.0)
    run_experiment(ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args=dict(TINY_MODEL),
                                    windows=windows, train=TrainConfig(epochs=1, lr=1e-3, batch_size=64,
                                                                       windows_per_epoch=256)), run, quiet=True)
    assert json.loads((run / "config.json").read_text())["windows"]["amplitude_horizon_s"] == 5.0
    name = next(iter(read_predictions(run)))
    seq = load_dataset(f"ronin:{tiny_dataset}", names=[name])[0]
    # the windows the run read: acc changed, gyro as recorded
    plain, walked = WindowSet([seq], WindowConfig(stride=20)), WindowSet([seq], windows)
    np.testing.assert_array_equal(plain.features[:, :3], walked.features[:, :3])
    assert np.abs(plain.features[:, 3:6] - walked.features[:, 3:6]).max() > 0.1
    streams_as_batch_and_says_so(run, seq, tmp_path, "the walker's own amplitude over the last 5 s taken out")


def streams_as_batch_and_says_so(run, seq, tmp_path, meaning: str) -> None:
    """``workbench infer RUN --stream`` on ``seq``'s samples gives the run's batch predictions (the walker's gain
    computed sample by sample), and the ONNX export's input meaning names what the input needs before the window."""
    from ckanio.deploy.streaming import write_imu_csv
    from ckanio.storage.run_folder import read_predictions
    out = tmp_path / "traj.csv"
    csv = write_imu_csv(seq, tmp_path / "imu.csv")
    assert main(["infer", str(run), "--stream", str(csv), "--out", str(out), "--backend", "torch", "--quiet"]) == 0
    got = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(got[:, 1:3], read_predictions(run)[seq.name]["v_pred"], atol=1e-4)
    pytest.importorskip("onnxruntime")
    assert main(["export", str(run), "--format", "onnx"]) == 0
    assert meaning in json.loads((run / "export" / "model.onnx.json").read_text())["input"]["meaning"]
