"""In a real browser: Debian's headless Chromium driven by playwright (never a downloaded
browser). Marked `browser`; CI installs chromium and runs them."""

import contextlib
import shutil

import numpy as np
import pytest
from polling import wait_for

pytestmark = pytest.mark.browser


def _not_blank(png: bytes) -> None:
    import io

    from PIL import Image
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(float)
    assert img.std() > 10, "screenshot is (nearly) one colour"
    assert len(np.unique(img.reshape(-1, 3)[::97], axis=0)) > 50, "screenshot has too few colours to be a rendered page"


@contextlib.contextmanager
def viewer_page(runs, evaluation=None):
    """The browser workbench on ``runs`` in headless Chromium, loaded: yields (app, page); stops the server after."""
    from workbench.browser import browser_page
    from workbench.viewer.app import ViewerApp
    app = ViewerApp(runs, port=0, evaluation=evaluation)
    try:
        with browser_page(1400, 1800) as page:
            page.goto(app.url, wait_until="load", timeout=60_000)
            page.get_by_text("whole test split").wait_for(timeout=30_000)
            yield app, page
    finally:
        app.stop()


@pytest.fixture(scope="module")
def chromium():
    if not shutil.which("chromium"):
        pytest.skip("Debian chromium is not installed (apt-get install chromium)")


def test_viser_page_connects_renders_and_checkbox_hides_line(chromium, two_runs, tmp_path):
    from workbench.browser import browser_page
    from workbench.viewer.app import ViewerApp

    app = ViewerApp(two_runs, port=0)
    try:
        with browser_page(1400, 900) as page:
            page.goto(app.url, wait_until="load", timeout=60_000)
            page.get_by_text("Connected").wait_for(timeout=30_000)
            assert wait_for(lambda: len(app.sessions) == 1, timeout=20)
            session = next(iter(app.sessions.values()))
            page.get_by_text("whole test split").wait_for(timeout=30_000)
            page.wait_for_timeout(3000)
            png = page.screenshot(path=str(tmp_path / "viser.png"))
            _not_blank(png)
            assert page.get_by_text("ATE yaw", exact=True).count() >= 2   # the metrics tables' yaw-aligned column
            label = app.data.labels[0]
            assert session.lines[label].visible
            page.get_by_role("checkbox", name=label, exact=True).click()
            assert wait_for(lambda: not session.lines[label].visible)
            assert session.lines[app.data.labels[1]].visible

            # a second tab gets its own session: changing it leaves the first alone
            second = page.context.new_page()
            second.goto(app.url, wait_until="load", timeout=60_000)
            second.get_by_text("whole test split").wait_for(timeout=30_000)
            assert wait_for(lambda: len(app.sessions) == 2, timeout=20)
            other = [s for s in app.sessions.values() if s is not session][0]
            names = app.data.sorted_names()
            other.sequence_dd.value = names[1]
            assert wait_for(lambda: other._seq().name == names[1], timeout=20)
            assert session.sequence_dd.value == names[0] and not session.lines[label].visible
            assert other.lines[label].visible
            second.close()
    finally:
        app.stop()


def test_rerun_web_viewer_renders_the_recording(chromium, tiny_run, tmp_path):
    """The bundled Rerun web viewer shows the recording's blueprint (SwiftShader needs ~40 s)."""
    from workbench.browser import browser_page
    from workbench.rerun.recording import write_recording
    from workbench.rerun.web_viewer import RerunWebViewer

    rrd = write_recording([tiny_run], tmp_path / "rec.rrd", quiet=True)
    with RerunWebViewer(rrd) as viewer, browser_page(1400, 900) as page:
        page.goto(viewer.url, wait_until="load", timeout=60_000)
        page.wait_for_timeout(45_000)
        png = page.screenshot(path=str(tmp_path / "rerun.png"))
    _not_blank(png)


def test_kan_graph_opens_and_an_edge_is_picked_in_the_browser(chromium, tiny_run, tmp_path):
    with viewer_page([tiny_run]) as (app, page):
        assert wait_for(lambda: len(app.sessions) == 1, timeout=20)
        session = next(iter(app.sessions.values()))
        page.get_by_text("KAN graph", exact=True).click()           # open the folder
        page.get_by_text("opacity: importance").first.wait_for(timeout=30_000)
        panel = session.kan_graph
        target = panel.edge_dd.options[2]
        page.get_by_label("edge (most important)").click()
        page.get_by_role("option", name=target, exact=True).click()  # pick the third most important edge
        want = target.split()[0]
        assert wait_for(lambda: panel.edge_dd.value == target and
                        f"edge {want}" in panel.edge_plot.figure.layout.title.text, timeout=20)
        page.get_by_text(f"edge {want}:", exact=False).first.wait_for(timeout=30_000)
        page.wait_for_timeout(2000)
        _not_blank(page.screenshot(path=str(tmp_path / "kan.png")))


def test_realism_report_renders_every_figure(chromium, tmp_path):
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    from workbench.browser import browser_page
    from workbench.cli import main

    v1 = write_dataset(tmp_path / "v1", 3, 0, SynthConfig.v1(duration_s=30.0))
    v2 = write_dataset(tmp_path / "v2", 3, 0, SynthConfig(duration_s=30.0))
    out = tmp_path / "realism"
    assert main(["data", "realism", f"synthetic:{v1}", f"synthetic:{v2}", "--label", "v1", "v2", "--out", str(out), "--quiet"]) == 0
    with browser_page(1300, 1800) as page:
        page.goto((out / "realism.html").as_uri(), wait_until="load")
        wait_for(lambda: page.evaluate("document.querySelectorAll('.js-plotly-plot .main-svg').length") >= 7, 60)
        assert page.evaluate("document.querySelectorAll('.js-plotly-plot').length") == 7
        assert page.evaluate("document.querySelectorAll('#fig-cadence .scatterlayer .trace').length") == 4  # 2 x (points, line)
        _not_blank(page.screenshot(path=str(tmp_path / "realism.png")))


def test_training_health_opens_in_the_browser(chromium, tiny_run, tmp_path):
    with viewer_page([tiny_run]) as (app, page):
        page.get_by_text("Training health", exact=True).click()     # open the folder
        page.get_by_text("loss over training").first.wait_for(timeout=30_000)
        page.get_by_text("update / weight per step").first.wait_for(timeout=30_000)
        page.wait_for_timeout(2000)
        _not_blank(page.screenshot(path=str(tmp_path / "health.png")))


def test_a_framed_run_s_evaluation_with_its_canonical_frame_in_the_browser(chromium, tiny_dataset, tmp_path):
    """A run in the canonical frame, shown from a `workbench eval` folder: the page says which evaluation it shows
    and how the frame sits against the walking direction, and draws (a rendered, not blank, page)."""
    from conftest import TINY_MODEL

    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.engine.execute import evaluate_run
    run = tmp_path / "framed"
    run_experiment(ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio",
                                    model_args={"frame": "canonical", "frame_hidden": 8, **TINY_MODEL},
                                    windows=WindowConfig(stride=40),
                                    train=TrainConfig(epochs=1, batch_size=64, lr=1e-3, epoch_snapshots=False)),
                   run, quiet=True)
    evaluate_run(run, quiet=True, backend="torch")
    with viewer_page([run], evaluation="torch__test-split") as (app, page):
        page.get_by_text("evaluations/torch__test-split/", exact=False).first.wait_for(timeout=30_000)
        page.get_by_text("canonical frame (thin arrows along its walk", exact=False).first.wait_for(timeout=30_000)
        page.wait_for_timeout(2000)
        _not_blank(page.screenshot(path=str(tmp_path / "frame.png")))


def test_a_heading_fused_run_shows_its_hold(chromium, tiny_run, tiny_dataset, tmp_path):
    """An inference with heading fusion in the browser workbench: the page says how far its hold is from the right
    one and draws the hold plot (a rendered, not blank, page)."""
    from workbench.cli import main
    out = tmp_path / "fused"
    assert main(["infer", str(tiny_run), "--data", f"ronin:{tiny_dataset}", "--out", str(out),
                 "--heading-fusion", "live-grip", "--quiet"]) == 0
    with viewer_page([out]) as (app, page):
        page.get_by_text("walked by heading fusion", exact=False).first.wait_for(timeout=30_000)
        page.get_by_text("heading hold (deg)", exact=False).first.wait_for(timeout=30_000)
        page.wait_for_timeout(2000)
        _not_blank(page.screenshot(path=str(tmp_path / "hold.png")))
