"""The canonical frame shown: predictions.h5 keeps each window's frame heading, analyze reports it against the
walking direction, the viewer and the recording draw it along the walk (ckanio/explain/frame_heading.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ckanio.explain.frame_heading import heading_offsets, offset_summary
from tests.conftest import TINY_MODEL


def test_the_offset_summary_on_planted_headings():
    rng = np.random.default_rng(0)
    walk = rng.uniform(-math.pi, math.pi, 2000)
    v = np.stack([np.cos(walk), np.sin(walk)], 1) * 1.2
    v[:100] *= 0.01                                                   # standing: no walking direction
    tracked = offset_summary(heading_offsets(v, walk + math.radians(30) + rng.normal(0, math.radians(5), 2000)))
    assert tracked["n"] == 1900 and tracked["mean_offset_deg"] == pytest.approx(30, abs=0.5)
    assert tracked["spread_deg"] == pytest.approx(5, abs=0.5) and tracked["resultant"] > 0.99
    unrelated = offset_summary(heading_offsets(v, rng.uniform(-math.pi, math.pi, 2000)))
    assert unrelated["resultant"] < 0.1 and unrelated["spread_deg"] > 75
    assert heading_offsets(v, walk + 2 * math.pi)[100:] == pytest.approx(0, abs=1e-9)   # wrapped


@pytest.fixture(scope="module")
def framed_run(tiny_dataset, tmp_path_factory):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    run = tmp_path_factory.mktemp("framed") / "run"
    run_experiment(ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio",
                                    model_args={"frame": "canonical", "frame_hidden": 8, **TINY_MODEL},
                                    windows=WindowConfig(stride=40),
                                    train=TrainConfig(epochs=1, batch_size=64, lr=1e-3, epoch_snapshots=False)),
                   run, quiet=True)
    return run


def test_predictions_analyze_viewer_and_recording_carry_the_frame(framed_run, tiny_run, tmp_path):
    from ckanio.explain.analysis import analyze, summary_markdown
    from ckanio.storage.run_folder import read_predictions
    from workbench import run_view
    from workbench.rerun.recording import write_recording
    from workbench.viewer.data import ViewerData
    from tests.rrd_read import read_rrd
    preds = read_predictions(framed_run)
    for p in preds.values():
        assert p["frame_heading"].shape == p["t_window"].shape and np.abs(np.abs(p["frame_det"]) - 1).max() < 1e-5
    assert all("frame_heading" not in p for p in read_predictions(tiny_run).values())   # a plain model has none
    a = analyze([framed_run])
    f = next(iter(a.frame.values()))
    assert f["n"] > 0 and 0 <= f["spread_deg"] <= 82
    assert "canonical frame against the walking direction" in summary_markdown(a)
    data = ViewerData([framed_run])
    seq = next(iter(data.sequences.values()))
    track = seq.tracks[0]
    assert track.frame_heading is not None
    arrows = run_view.window_arrows(seq.t, track.p, seq.t_window, track.frame_heading)
    assert arrows.shape[1:] == (2, 3) and 10 <= len(arrows) <= len(seq.t_window)
    h = track.frame_heading[::max(1, len(seq.t_window) // run_view.FRAME_ARROWS)][:len(arrows)]
    d = arrows[:, 1, :2] - arrows[:, 0, :2]
    np.testing.assert_allclose(np.arctan2(d[:, 1], d[:, 0]), np.angle(np.exp(1j * h)), atol=1e-5)
    rrd = write_recording([framed_run], tmp_path / "r.rrd", quiet=True)
    entities = read_rrd(rrd)
    name = next(iter(preds))
    assert any(e.endswith(f"{name}/world/ckanio/frame") for e in entities), sorted(entities)[:20]
    assert any(f"{name}/frame_offset/" in e for e in entities)
