"""The PDR baseline (ckanio/models/pdr.py): Weinberg's step length times the step frequency along the
device's forward axis, checked on a planted window by hand, fitted in closed form on a planted handheld walk
and run through the ordinary train/eval pipeline (which gives it the forward-axis channels)."""

import numpy as np
import pytest
import torch

from ckanio.data.synthetic.generate import SynthConfig, synthesize
from ckanio.data.windows import WindowConfig, WindowSet
from ckanio.eval.evaluate import evaluate_model
from ckanio.models import create_model


def test_a_planted_window_by_hand():
    rate, f, amp, theta = 200.0, 1.75, 2.0, 0.6
    t = np.arange(800) / rate
    x = np.zeros((1, 9, 800), np.float32)
    x[0, 5] = 9.81 + amp * np.sin(2 * np.pi * f * t)
    x[0, 6], x[0, 7] = np.cos(theta), np.sin(theta)  # forward axis in the world frame
    model = create_model("pdr", window=200, rate_hz=rate)
    with torch.no_grad():
        model.k.fill_(0.5)
        v = model(torch.from_numpy(x))[0].numpy()
    span = 2 * amp * np.max(np.abs(np.sin(2 * np.pi * f * t[-200:])))  # max - min over the last window
    assert np.degrees(np.arctan2(v[1], v[0])) == pytest.approx(np.degrees(theta), abs=1e-3)
    assert np.linalg.norm(v) == pytest.approx(0.5 * f * span ** 0.25, rel=0.02)  # f on a 1/32 Hz grid
    x[0, 5] = 9.81 + 0.2 * np.sin(2 * np.pi * f * t)  # a phone at rest: no steps
    with torch.no_grad():
        assert np.linalg.norm(model(torch.from_numpy(x))[0].numpy()) == 0.0


def _part(seq, sl):
    from dataclasses import replace
    return replace(seq, name=f"{seq.name}_{sl.start}", t=seq.t[sl] - seq.t[sl][0], gyro=seq.gyro[sl], acc=seq.acc[sl],
                   q_world_device=seq.q_world_device[sl], p_world=seq.p_world[sl],
                   v_world=None if seq.v_world is None else seq.v_world[sl])


def test_fitted_on_a_handheld_walk_walks_as_far_on_its_second_half():
    # one walker (Weinberg's K is personal: stature and how the hand passes the bounce on), fitted on the first
    # 90 s, scored on the next 90 s
    cfg = WindowConfig(window=200, stride=20, history=4, forward_axis=True)
    # generator v2's world, where K was calibrated (v3's cadence law and rocking hand are measured in docs/real-walks.md)
    whole = synthesize(1, SynthConfig.of(2, duration_s=180.0, placements=("handheld",))).true_sequence()
    half = whole.n // 2
    walks = [_part(whole, slice(0, half)), _part(whole, slice(half, whole.n))]
    model = create_model("pdr", window=200, rate_hz=200.0).eval()
    model.calibrate(WindowSet(walks[:1], cfg))
    assert 0.2 < model.k.item() < 1.0
    r = evaluate_model(model, walks[1:], cfg, device="cpu", quiet=True)[0]
    assert 0.85 <= r["metrics"]["path_ratio"] <= 1.15, r["metrics"]
    heading_error = np.degrees(np.abs(np.angle(
        (r["v_pred"][:, 0] + 1j * r["v_pred"][:, 1]) * np.conj(r["v_gt"][:, 0] + 1j * r["v_gt"][:, 1]))))
    moving = np.linalg.norm(r["v_gt"], axis=1) > 0.5
    assert np.median(heading_error[moving]) < 10


def test_trains_and_evaluates_through_the_cli(tmp_path, tiny_dataset):
    from workbench.cli import main
    run = tmp_path / "pdr"
    assert main(["train", "--data", f"synthetic:{tiny_dataset}", "--model", "pdr", "--epochs", "1",
                 "--windows-per-epoch", "500", "--out", str(run), "--quiet"]) == 0
    import json
    c = json.loads((run / "config.json").read_text())
    assert c["windows"]["forward_axis"] is True and c["windows"]["history"] == 4
    assert c["model"]["args"]["rate_hz"] == 200.0
    assert (run / "metrics.json").is_file()


def test_heading_twist_walks_an_upright_phone_where_the_y_axis_points_up():
    """The same planted steps, the phone held upright (tilted 85 deg towards the face) and facing theta: its y axis
    keeps a twentieth of itself on the horizontal, which a tilt past vertical turns backwards; the twist does not."""
    rate, f, amp, theta = 200.0, 1.75, 2.0, 0.6
    t = np.arange(800) / rate
    x = np.zeros((1, 12, 800), np.float32)
    x[0, 5] = 9.81 + amp * np.sin(2 * np.pi * f * t)
    for tilt, sign in ((np.radians(85), 1), (np.radians(95), -1)):
        y_h = np.cos(tilt)                                   # what is left of the y axis on the horizontal
        x[0, 6], x[0, 7], x[0, 8] = -np.sin(theta) * y_h, np.cos(theta) * y_h, np.sin(tilt)
        x[0, 9], x[0, 10] = -np.sin(theta), np.cos(theta)    # geometry.device_heading of the same phone
        y_model, twist = create_model("pdr", window=200, rate_hz=rate), create_model("pdr", window=200, rate_hz=rate,
                                                                                    heading="twist")
        with torch.no_grad():
            v_y, v_t = y_model(torch.from_numpy(x[:, :9])), twist(torch.from_numpy(x))
        face = np.array([-np.sin(theta), np.cos(theta)])
        assert float(v_t[0] @ torch.from_numpy(face).float()) / float(v_t[0].norm()) == pytest.approx(1.0, abs=1e-5)
        assert np.sign(float(v_y[0] @ torch.from_numpy(face).float())) == sign
        assert float(v_t.norm()) == pytest.approx(float(v_y.norm()), rel=1e-5)   # the same speed
    assert twist.recorded_args() == {"heading": "twist"} and y_model.recorded_args() == {}
    with pytest.raises(ValueError, match="12 input channels"):
        twist(torch.from_numpy(x[:, :9]))


def test_heading_twist_is_planned_with_the_heading_channels(tmp_path, tiny_dataset):
    from workbench.cli import main
    run = tmp_path / "pdr"
    assert main(["train", "--data", f"synthetic:{tiny_dataset}", "--model", "pdr", "--model-args", "heading", "twist",
                 "--epochs", "1", "--windows-per-epoch", "500", "--out", str(run), "--quiet"]) == 0
    import json
    c = json.loads((run / "config.json").read_text())
    assert c["windows"]["forward_axis"] is True and c["windows"]["device_heading"] is True
    assert c["model"]["args"]["heading"] == "twist"
    assert json.loads((run / "metrics.json").read_text())["mean"]["path_ratio"] > 0
