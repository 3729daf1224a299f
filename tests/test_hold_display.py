"""A heading-fused run's hold shown (ckanio/eval/heading_fusion.py true_hold): the hold that was right read back from
what predictions.h5 keeps, against planted walks; the viewer plots it beside the run's hold and says how far apart
they are, the recording logs both under /S/hold with a view of its own; a run without fusion has none of it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ckanio.eval.heading_fusion import WALK, fuse_heading, true_hold


def test_the_right_hold_is_the_walking_direction_against_the_phones_heading():
    rng = np.random.default_rng(0)
    k = 3000
    psi = np.cumsum(rng.normal(0, 0.05, k))                          # the phone's heading
    right = np.radians(10) + np.where(np.arange(k) < 1500, 0.0, np.radians(-160))   # a grip change halfway
    walk = psi + right
    speed = rng.uniform(0.6, 1.4, k)
    speed[:50] = 0.05                                                  # standing: no direction
    v_gt = np.stack([speed * np.cos(walk), speed * np.sin(walk)], 1)
    model = v_gt + rng.normal(0, 0.2, v_gt.shape)
    fused, h = fuse_heading(model, psi, np.arange(k) * 0.05, WALK)
    got = true_hold(fused, h, v_gt)
    moving = (np.hypot(model[:, 0], model[:, 1]) >= 0.2) & (speed >= 0.2)
    assert np.isnan(got[:50]).all() and np.array_equal(np.isfinite(got), moving) and moving[50:].mean() > 0.99
    err = np.angle(np.exp(1j * (got[moving] - right[moving])))         # the planted hold, to the float
    assert np.abs(err).max() < 1e-9
    assert np.abs(got[moving] - h[moving]).max() <= math.pi + 1e-12   # drawn within pi of the run's hold


@pytest.fixture(scope="module")
def fused_run(tiny_run, tiny_dataset, tmp_path_factory):
    from workbench.cli import main
    out = tmp_path_factory.mktemp("fused") / "walk"
    assert main(["infer", str(tiny_run), "--data", f"ronin:{tiny_dataset}", "--out", str(out),
                 "--heading-fusion", "walk", "--quiet"]) == 0
    return out


def test_the_viewer_plots_the_hold_and_says_how_far_off_it_is(fused_run, tiny_run):
    import viser

    from workbench.viewer.data import ViewerData
    from workbench.viewer.session import WorkbenchSession
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        data = ViewerData([fused_run])
        s = WorkbenchSession(data, server.gui, server.scene)
        try:
            seq, track = s._seq(), s._seq().tracks[0]
            assert track.hold is not None and track.right_hold.shape == track.hold.shape
            traces = {d.name: d for d in s.hold_plot.figure.data}
            shown = np.asarray(traces[f"hold {track.label}"].y, float)
            keep = np.linspace(0, len(seq.t_window) - 1, len(shown)).round().astype(int)
            np.testing.assert_allclose(shown, np.degrees(track.hold[keep]), atol=1e-6)
            assert f"right hold for {track.label}" in traces
            assert "walked by heading fusion" in s.metrics_md.content and "from the right one" in s.metrics_md.content
        finally:
            s.close()
        plain = WorkbenchSession(ViewerData([tiny_run]), server.gui, server.scene)
        try:
            assert plain.hold_plot is None and "heading fusion" not in plain.metrics_md.content
        finally:
            plain.close()
    finally:
        server.stop()


def test_the_recording_logs_both_holds_with_a_view(fused_run, tiny_run, tmp_path):
    from tests.rrd_read import read_rrd
    from workbench import run_view
    from workbench.rerun.blueprint import build_blueprint
    from workbench.rerun.recording import write_recording
    entities = read_rrd(write_recording([fused_run], tmp_path / "fused.rrd", quiet=True))
    run = run_view.RunView.load(fused_run)
    name = run.sequences()[0]
    holds = [e for e in entities if f"/{name}/hold/" in e]
    assert any(e.endswith("/truth") for e in holds) and any(not e.endswith("/truth") for e in holds), holds
    assert build_blueprint(run.sequences(), ["m"], [run]) is not None
    plain = read_rrd(write_recording([tiny_run], tmp_path / "plain.rrd", quiet=True))
    assert not any("/hold/" in e for e in plain)
