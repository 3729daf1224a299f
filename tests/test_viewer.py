"""The Viser workbench in-process: GUI handles driven from Python fire their callbacks and the
scene and plots follow. (tests/test_browser.py drives it from a real browser.)"""

import contextlib
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import sigint_default  # noqa: E402
from polling import wait_for

from ckanio.utils.errors import RunError
from workbench.viewer.data import ViewerData, expand_runs
from workbench.viewer.session import WorkbenchSession

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def app(two_runs):
    import viser
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    data = ViewerData(two_runs)
    session = WorkbenchSession(data, server.gui, server.scene)
    yield server, data, session
    session.close()
    server.stop()


def test_selecting_a_sequence_swaps_the_trajectories(app):
    server, data, s = app
    names = data.sorted_names()
    assert s.sequence_dd.value == names[0] and len(names) >= 2
    seq0 = data.sequences[names[0]]
    np.testing.assert_allclose(s.lines["gt"].points[:, 0], seq0.p_gt[seq0.drawn][:-1], atol=1e-5)
    s.sequence_dd.value = names[1]
    seq1 = data.sequences[names[1]]
    assert wait_for(lambda: s.lines["gt"].points.shape[0] == len(seq1.drawn) - 1 and
                    np.allclose(s.lines["gt"].points[:, 0], seq1.p_gt[seq1.drawn][:-1], atol=1e-5))
    label = data.labels[1]
    track = s._seq().tracks[1]
    np.testing.assert_allclose(s.lines[label].points[:, 0], track.p[s._seq().drawn][:-1], atol=1e-5)


def test_toggling_a_model_hides_it_and_its_plot_traces(app):
    server, data, s = app
    label = data.labels[0]
    assert s.lines[label].visible
    s.model_cbs[label].value = False
    assert wait_for(lambda: not s.lines[label].visible and not s.markers[label].visible)
    assert wait_for(lambda: label not in {t.name for t in s.pde_time_plot.figure.data})
    assert s.lines[data.labels[1]].visible
    s.model_cbs[label].value = True
    assert wait_for(lambda: s.lines[label].visible)
    s.color_by_error.value = True
    assert wait_for(lambda: np.asarray(s.lines[label].colors).shape == s.lines[label].points.shape)


def test_slider_moves_markers_to_the_right_positions(app):
    server, data, s = app
    seq = s._seq()
    t = float(seq.t[len(seq.t) // 2]) + 0.001
    s.time_slider.value = t
    f = seq.frame_at(t)
    assert wait_for(lambda: np.allclose(s.markers["gt"].position, seq.p_gt[f], atol=1e-5))
    for tr in seq.tracks:
        np.testing.assert_allclose(s.markers[tr.label].position, tr.p[f], atol=1e-5)
    # the IMU plot shows the 6 channels of the window under the slider
    k = seq.window_at(t)
    s0 = int(seq.window_start[k])
    assert wait_for(lambda: np.allclose(s.imu_plot.figure.data[3].y, seq.features[s0:s0 + 200, 3]))
    # the highlighted IMU window covers the window under the slider
    k = seq.window_at(t)
    pts = s.windows[data.labels[0]].points.reshape(-1, 3)
    centre = seq.frame_at(float(seq.t_window[k]))
    assert np.linalg.norm(pts - seq.tracks[0].p[centre], axis=1).min() < 0.5


def test_plots_hold_the_right_data(app):
    server, data, s = app
    seq = s._seq()
    fig = s.pde_time_plot.figure
    trace = [d for d in fig.data if d.name == data.labels[0]][0]
    expect = 100 * seq.tracks[0].pde[seq.drawn]
    got = np.asarray(trace.y, float)
    np.testing.assert_allclose(got[np.isfinite(expect)], expect[np.isfinite(expect)])
    np.testing.assert_allclose(trace.x, seq.t[seq.drawn])
    vel = s.vel_plot.figure
    gt = [d for d in vel.data if d.name == "vx gt"][0]
    assert len(gt.y) == min(len(seq.v_gt), 1000)
    # activation explorer: the learned curve is the layer's own phi for that channel
    from ckanio.models.layers.chebykan import chebykan_layers
    from workbench import run_view
    layer = dict(chebykan_layers(data.runs[0].model))[s.act_layer.value]
    s.act_channel.value = 2
    curve = run_view.activation_curves(layer, run_view.x_grid())["mean"][2]
    assert wait_for(lambda: np.allclose([d for d in s.act_plot.figure.data if d.name == "learned φ(x)"][0].y, curve))
    # EKSA panel shows the map of the window under the slider, exact kernel beside it
    heat = [d for d in s.eksa_plot.figure.data if d.type == "heatmap"]
    assert len(heat) == 2 and np.asarray(heat[0].z).shape[0] == np.asarray(heat[0].z).shape[1] > 1
    np.testing.assert_allclose(np.asarray(heat[0].z).sum(1), 1.0, rtol=1e-4)


def test_the_metrics_table_shows_the_yaw_aligned_ate_the_demo_prints(app):
    server, data, s = app
    seq = s._seq()
    text = s.metrics_md.content
    assert "| ATE yaw |" in text and "after the best rotation about the start point" in text
    for tr in seq.tracks:                      # this walk's row, then the split's mean, each with its own figure
        assert f"| {tr.label} |" in text and f"| {tr.metrics['ate_yaw_aligned_m']:.2f} |" in text
    mean = np.mean([x.tracks[0].metrics["ate_yaw_aligned_m"] for x in data.sequences.values()])
    assert data.split_means()[data.labels[0]]["ate_yaw_aligned_m"] == pytest.approx(mean)
    assert text.count(f"| {mean:.2f} |") >= 1


def test_sort_by_metric_worst_first(app):
    server, data, s = app
    s.sort_dd.value = "ate_m"
    worst = max(data.sequences, key=lambda n: np.mean([t.metrics["ate_m"] for t in data.sequences[n].tracks]))
    assert wait_for(lambda: list(s.sequence_dd.options)[0] == worst)


def test_server_port_is_freed_after_stop(two_runs):
    from workbench.viewer.app import ViewerApp
    app = ViewerApp(two_runs, port=0)
    port = app.server.get_port()
    app.stop()
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", port))  # raises if still taken


def test_bad_runs_give_one_clear_error(tiny_run, tmp_path):
    with pytest.raises(RunError, match="does not exist"):
        expand_runs([tmp_path / "nope"])
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(RunError, match="no config.json"):
        expand_runs([empty])
    bad = tmp_path / "nopred"
    shutil.copytree(tiny_run, bad)
    (bad / "predictions.h5").unlink()
    r = subprocess.run([sys.executable, "-m", "workbench.cli", "view", str(bad)], capture_output=True, text=True,
                       cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, timeout=60)
    assert r.returncode == 2 and "predictions.h5: missing" in r.stderr and "Traceback" not in r.stderr


def test_view_cli_serves_until_ctrl_c_and_frees_the_port(tiny_run):
    import re
    import signal
    import urllib.request
    proc = subprocess.Popen([sys.executable, "-m", "workbench.cli", "view", str(tiny_run)], cwd=ROOT, preexec_fn=sigint_default,
                            env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        port = None
        for _ in range(30):
            line = proc.stdout.readline()
            m = re.search(r"workbench for .*: http://127\.0\.0\.1:(\d+)", line)
            if m:
                port = int(m.group(1))
                break
        assert port, "no URL printed"
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as resp:
            assert resp.status == 200
    finally:
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=20)
    assert rc == 0
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", port))


def test_viewer_with_a_baseline_side_by_side(tiny_run, resnet_run):
    import viser
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        data = ViewerData([tiny_run, resnet_run])
        s = WorkbenchSession(data, server.gui, server.scene)
        assert data.labels == ["ckanio", "ronin-resnet"] and s.kan_labels == ["ckanio"]
        assert s.lines["ronin-resnet"].visible
        s.model_cbs["ronin-resnet"].value = False
        assert wait_for(lambda: not s.lines["ronin-resnet"].visible and s.lines["ckanio"].visible)
        only_resnet = WorkbenchSession(ViewerData([resnet_run]), server.gui, server.scene)
        assert only_resnet.act_model is None and "None of these models" in only_resnet.eksa_md.content
    finally:
        server.stop()


def test_runs_on_other_frames_are_refused_with_a_clear_error(tiny_run, tmp_path):
    import h5py
    other = tmp_path / "other"
    shutil.copytree(tiny_run, other)
    with h5py.File(other / "predictions.h5", "r+") as f:
        g = next(iter(f.values()))
        t = g["t"][()]
        del g["t"]
        g["t"] = t + 0.5
    with pytest.raises(RunError, match="same --window and --stride"):
        ViewerData([tiny_run, other])


def test_play_clicked_twice_quickly_runs_one_loop_at_one_speed(app):
    server, data, session = app
    session.speed.value = 5.0
    session.time_slider.value = 0.0
    t0 = time.monotonic()
    session.toggle_play()                     # play
    session.toggle_play()                     # pause
    session.toggle_play()                     # play again: three clicks within 50 ms
    assert time.monotonic() - t0 < 0.05
    assert session.playing
    time.sleep(1.0)
    session.toggle_play()
    advanced = float(session.time_slider.value)
    assert session.play_loops_started == 1 and session._player.is_alive()
    assert 0.5 * 5.0 <= advanced <= 1.5 * 5.0, advanced  # one loop: ~speed x 1 s, not twice that
    assert not session.playing


def test_why_it_drifts_panel_and_its_worst_segment_buttons(app):
    server, data, session = app
    seq = session._seq()
    panel = session.drift
    assert set(panel.decomps) == set(data.labels) and "heading" in panel.md.content
    assert 1 <= len(panel.buttons) <= 5 and len(panel.buttons) == len(panel.segments)
    start = panel.segments[0][0]
    panel.buttons[0]._impl.update_cb[0](None)             # what a click calls
    wait_for(lambda: abs(session.time_slider.value - start) < 1e-6)
    names = {tr.name for tr in session.drift.plot.figure.data}
    assert {f"{label}: heading" for label in data.labels} <= names
    session.model_cbs[data.labels[1]].value = False       # hidden models leave the split plot too
    wait_for(lambda: not any(tr.name.startswith(data.labels[1] + ":") for tr in session.drift.plot.figure.data))
    other = [n for n in data.sorted_names() if n != seq.name]
    if other:                                             # a new walk gets its own buttons
        session.sequence_dd.value = other[0]
        wait_for(lambda: session._seq().name == other[0] and panel.segments and
                 all(b.label.endswith(")") for b in panel.buttons))


def test_attribution_panel_explains_the_window_under_the_slider(app):
    pytest.importorskip("captum")
    server, data, session = app
    session.time_slider.value = float(session._seq().t_window[5])
    session.attribution.update()
    a = session.attribution.last
    assert a is not None and a.values.shape == (6, data.runs[0].window)
    assert abs(a.values.sum() - (a.f_x - a.f_baseline)) <= 0.01 * abs(a.f_x - a.f_baseline) + 1e-6
    heat = session.attribution.plot.figure.data[0]
    assert heat.type == "heatmap" and np.asarray(heat.z).shape == (6, data.runs[0].window)
    assert "within" in session.attribution.md.content


def test_kan_graph_panel_shows_the_stem_graph_and_an_edge(app):
    server, data, session = app
    panel = session.kan_graph
    assert panel.layer_dd.value == "stem.0"
    fig = panel.graph.figure
    assert any(tr.name == "inputs" for tr in fig.data) and "opacity: importance" in fig.layout.title.text
    o, c, v = panel.edges().top("stem.0")[0]
    assert (panel.out_sl.value, panel.in_sl.value) == (o, c) and "importance" in panel.formula.content
    assert v == pytest.approx(panel.edges().scores["stem.0"].max())
    second = panel.edge_dd.options[1]                     # picking another edge shows it
    panel.edge_dd.value = second
    want = second.split()[0]
    wait_for(lambda: f"edge {want}" in panel.edge_plot.figure.layout.title.text)
    names = [tr.name for tr in panel.edge_plot.figure.data]
    assert "inputs seen" in names and f"φ {want}" in names and "c0·T0" in names
    wide = [n for n in panel.layer_dd.options if n != "stem.0"][-1]
    panel.layer_dd.value = wide                           # a wide layer: the importance heatmap
    wait_for(lambda: panel.graph.figure.data and panel.graph.figure.data[0].type == "heatmap")


@contextlib.contextmanager
def lone_session(runs):
    """One in-process workbench session over ``runs`` (its server stopped afterwards)."""
    import viser
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        session = WorkbenchSession(ViewerData(runs), server.gui, server.scene)
        yield session
        session.close()
    finally:
        server.stop()


def test_kan_graph_says_no_learnable_activations_for_baselines(resnet_run):
    with lone_session([resnet_run]) as session:
        assert session.kan_graph.model_dd is None and "No learnable activations" in session.kan_graph.md.content


def test_epoch_slider_shows_the_activation_after_each_epoch(app):
    server, data, session = app
    snap = data.runs[0].snapshots
    assert snap is not None and session.act_epoch.visible and session.act_epoch.max == max(len(snap["epoch"]), 2)
    session.act_epoch.value = 1
    wait_for(lambda: any(tr.name == "after epoch 1" for tr in session.act_plot.figure.data))
    tr = next(tr for tr in session.act_plot.figure.data if tr.name == "after epoch 1")
    layer, ch = session.act_layer.value, int(session.act_channel.value)
    np.testing.assert_allclose(np.asarray(tr.y), snap[f"{layer}/curves"][0, ch].astype(float))


def test_a_run_still_training_is_shown_with_its_best_checkpoint(tiny_run, tmp_path):
    import viser
    run = Path(shutil.copytree(tiny_run, tmp_path / "training"))
    for f in ("predictions.h5", "metrics.csv", "metrics.json"):
        (run / f).unlink()                                # what a run folder holds mid-training
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        data = ViewerData([run])
        assert data.runs[0].training and len(data.sequences) >= 1
        session = WorkbenchSession(data, server.gui, server.scene)
        assert "still training" in session.metrics_md.content
        session.close()
    finally:
        server.stop()
    assert sorted(p.name for p in run.iterdir()) == sorted(p.name for p in tiny_run.iterdir()
                                                           if p.name not in ("predictions.h5", "metrics.csv",
                                                                             "metrics.json"))  # nothing written


def test_training_health_panel_shows_verdicts_loss_and_a_heatmap_per_metric(app):
    from ckanio.explain.health import read_health, verdicts
    server, data, session = app
    panel = session.health
    h = read_health(data.runs[0].path)
    assert panel.model_dd.value == data.labels[0] and verdicts(h)[0] in panel.md.content
    loss = panel.loss_plot.figure
    assert list(loss.data[0].x) == list(h["step"]) and loss.data[1].name == "validation loss (epoch end)"
    heat = panel.heat_plot.figure.data[0]
    assert heat.type == "heatmap" and list(heat.y) == h["layers"]                  # update/weight: every layer
    panel.metric_dd.value = "saturation"                                            # a KAN-only metric
    wait_for(lambda: list(panel.heat_plot.figure.data[0].y) == [n for n, k in zip(h["layers"], h["kinds"]) if k == "kan"])
    assert np.allclose(np.asarray(panel.heat_plot.figure.data[0].z, float)[0], h["saturation"][:, 0])


def test_training_health_panel_says_when_no_run_has_a_record(tiny_run, tmp_path):
    old = tmp_path / "old"
    shutil.copytree(tiny_run, old)
    (old / "health.h5").unlink()                                                     # a run trained before the record
    with lone_session([old]) as session:
        assert session.health.model_dd is None and "No training-health record" in session.health.md.content
