"""One browser tab's workbench: its own GUI controls and 3-D scene over the shared ViewerData.

Shared by all tabs: the loaded runs (read-only). Per tab: the selected sequence, visible models,
time, play state, activation/EKSA selections, and every scene node. So one tab scrubbing or
hiding a model never changes another tab.

Scene (world frame, z up; 2-D predictions lie in z = 0): /grid, /traj/gt, /traj/<model> line
segments; /now/<key> marker frames at the slider time; /window/<key> the stretch of trajectory
covered by the IMU window under the slider (whose 6 channels the "IMU window" plot shows).
"""

from __future__ import annotations

import threading
import time

import numpy as np

from ckanio.explain import attention_stats
from ckanio.models.layers.chebykan import chebykan_layers
from workbench import run_view
from workbench.figures import plots
from workbench.figures.colors import GT_COLOR, hex_color
from workbench.viewer.data import SequenceData, ViewerData
from workbench.viewer.panels.drift import AttributionPanel, DriftPanel
from workbench.viewer.panels.health import HealthPanel
from workbench.viewer.panels.kan import KanGraphPanel

SORT_KEYS = ("name", "ate_m", "rte_m", "pde")


def _segments(p: np.ndarray) -> np.ndarray:
    """(N, 3) polyline -> (N-1, 2, 3) float32 segments."""
    return np.stack([p[:-1], p[1:]], axis=1).astype(np.float32)


def _error_colors(err: np.ndarray) -> np.ndarray:
    """(N,) error -> (N-1, 2, 3) uint8 from green (no error) to red (the sequence's largest)."""
    u = np.clip(err / max(float(np.nanmax(err)), 1e-9), 0, 1)
    rgb = np.stack([255 * u, 200 * (1 - u), 40 * np.ones_like(u)], 1).astype(np.uint8)
    return np.ascontiguousarray(np.stack([rgb[:-1], rgb[1:]], axis=1))


class WorkbenchSession:
    def __init__(self, data: ViewerData, gui, scene, camera=None) -> None:
        self.data, self.gui, self.scene, self.camera = data, gui, scene, camera
        self.lock = threading.RLock()
        self._play, self._closed, self._play_lock = threading.Event(), threading.Event(), threading.Lock()
        self.play_loops_started = self.play_steps = 0
        self.lines: dict[str, object] = {}
        self.markers: dict[str, object] = {}
        self.windows: dict[str, object] = {}
        self._last_window: tuple[str, int] | None = None
        self._build_gui()
        self.select(self.sequence_dd.value)
        self._player = threading.Thread(target=self._play_loop, daemon=True, name="workbench-play")
        self._player.start()

    # ---- GUI -------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui, data = self.gui, self.data
        gui.configure_theme(control_width="large", show_share_button=False)
        self.scene.add_grid("/grid", width=200.0, height=200.0, cell_size=1.0, section_size=10.0, plane="xy")
        with gui.add_folder("Sequence"):
            self.sort_dd = gui.add_dropdown("sort by", SORT_KEYS, initial_value="name",
                                            hint="metrics sort worst first (mean over models)")
            self.sequence_dd = gui.add_dropdown("sequence", data.sorted_names("name"))
            self.time_slider = gui.add_slider("time (s)", 0.0, 1.0, 0.05, 0.0)
            self.play_btn = gui.add_button("play / pause")
            self.speed = gui.add_slider("speed (x)", 1.0, 50.0, 1.0, 10.0)
        with gui.add_folder("Models"):
            self.gt_cb = gui.add_checkbox("ground truth", True)
            self.model_cbs = {label: gui.add_checkbox(label, True, hint=f"colour {hex_color(c)}")
                              for label, c in zip(data.labels, data.colors)}
            self.color_by_error = gui.add_checkbox("colour predictions by error", False)
            self.legend = gui.add_markdown(self._legend_md())
        with gui.add_folder("Metrics"):
            self.metrics_md = gui.add_markdown("")
        with gui.add_folder("Plots"):
            self.pde_time_plot = gui.add_plotly(plots.pde_figure(self._seq(), set(), "time"), aspect=1.6)
            self.pde_dist_plot = gui.add_plotly(plots.pde_figure(self._seq(), set(), "distance"), aspect=1.6)
            self.vel_plot = gui.add_plotly(plots.velocity_figure(self._seq(), set()), aspect=1.2)
            fused = any(tr.hold is not None for sq in data.sequences.values() for tr in sq.tracks)
            self.hold_plot = gui.add_plotly(plots.hold_figure(self._seq(), set()), aspect=1.6) if fused else None
            self._imu_fig = plots.imu_window_figure(np.zeros(2), np.zeros((2, 6)))
            self.imu_plot = gui.add_plotly(self._imu_fig, aspect=1.0)
            self.attribution = AttributionPanel(self)
        self.drift = DriftPanel(self)
        # models with Chebyshev-KAN layers (the baselines have none)
        self.kan_labels = [l for l, r in zip(data.labels, data.runs) if chebykan_layers(r.model)]
        self.act_model = self.act_layer = self.act_channel = self.act_plot = self.eksa_plot = self.act_epoch = None
        self.eksa_diagnostic = ""
        with gui.add_folder("Inside the model"):
            self.eksa_md = gui.add_markdown("")
            if self.kan_labels:
                self.act_model = gui.add_dropdown("model", self.kan_labels)
                self.act_layer = gui.add_dropdown("ChebyKAN layer", self._layer_names(self.kan_labels[0]))
                self.act_channel = gui.add_slider("input channel", 0, 5, 1, 0)
                n_epochs = self._n_epochs(self.kan_labels[0])
                self.act_epoch = gui.add_slider("epoch", 1, max(n_epochs, 2), 1, max(n_epochs, 1),
                                                visible=n_epochs > 0,
                                                hint="the curve after this epoch (RUN/epochs.h5), beside the best model's")
                self.act_plot = gui.add_plotly(plots.activation_figure(self._run(), self.act_layer.value, 0,
                                                                       n_epochs - 1 if n_epochs else None), aspect=1.4)
                self._eksa_fig = plots.eksa_figure(np.zeros((2, 2)), np.zeros((2, 2)))
                self.eksa_plot = gui.add_plotly(self._eksa_fig, aspect=1.8)  # viser: height / width
                self._sync_channel_slider()
            else:
                self.eksa_md.content = "*None of these models has Chebyshev-KAN layers or EKSA to look inside.*"
        self.kan_graph = KanGraphPanel(self)  # computed when first opened (a layer or model picked)
        self.health = HealthPanel(self)

        self.sort_dd.on_update(lambda _: self._resort())
        self.sequence_dd.on_update(lambda _: self.select(self.sequence_dd.value))
        self.time_slider.on_update(lambda _: self.set_time(self.time_slider.value))
        self.play_btn.on_click(lambda _: self.toggle_play())
        for cb in [self.gt_cb, self.color_by_error, *self.model_cbs.values()]:
            cb.on_update(lambda _: self._refresh_visibility())
        if self.act_model is not None:
            self.act_model.on_update(lambda _: self._model_changed())
            self.act_layer.on_update(lambda _: (self._sync_channel_slider(), self._update_activation()))
            self.act_channel.on_update(lambda _: self._update_activation())
            self.act_epoch.on_update(lambda _: self._update_activation())

    def _legend_md(self) -> str:
        rows = [f"<span style='color:{hex_color(GT_COLOR)}'>■</span> ground truth"]
        rows += [f"<span style='color:{hex_color(c)}'>■</span> {label}" for label, c in zip(self.data.labels, self.data.colors)]
        return "  \n".join(rows)

    def _layer_names(self, label: str) -> list[str]:
        run = self.data.runs[self.data.labels.index(label)]
        return [name for name, _ in chebykan_layers(run.model)]

    def _run(self):
        return self.data.runs[self.data.labels.index(self.act_model.value)]

    def _sync_channel_slider(self) -> None:
        layer = dict(chebykan_layers(self._run().model))[self.act_layer.value]
        self.act_channel.max = layer.in_channels - 1
        if self.act_channel.value > layer.in_channels - 1:
            self.act_channel.value = 0

    def _seq(self) -> SequenceData:
        return self.data.sequences[self.sequence_dd.value]

    def visible_models(self) -> set[str]:
        return {label for label, cb in self.model_cbs.items() if cb.value}

    # ---- actions ---------------------------------------------------------------------------
    def _resort(self) -> None:
        current = self.sequence_dd.value
        self.sequence_dd.options = self.data.sorted_names(self.sort_dd.value)
        self.sequence_dd.value = current

    def select(self, name: str) -> None:
        """Show sequence ``name``: new lines, markers, plots, metrics; time back to the start."""
        with self.lock:
            seq = self.data.sequences[name]
            for handle in [*self.lines.values(), *self.markers.values(), *self.windows.values()]:
                handle.remove()
            self.lines, self.markers, self.windows = {}, {}, {}
            idx = seq.drawn
            self.lines["gt"] = self.scene.add_line_segments("/traj/gt", _segments(seq.p_gt[idx]), GT_COLOR, thickness=0.12)
            for tr in seq.tracks:
                self.lines[tr.label] = self.scene.add_line_segments(f"/traj/{tr.label}", _segments(tr.p[idx]), tr.color,
                                                                    thickness=0.08)
            framed = [tr for tr in seq.tracks if tr.frame_heading is not None]
            if framed:  # the canonical frame's first axis along each such model's walk, the walking direction along the truth
                from ckanio.explain.frame_heading import walking_direction
                walking = walking_direction(seq.v_gt)
                self.lines["gt frame"] = self.scene.add_line_segments(
                    "/frame/gt", run_view.window_arrows(seq.t, seq.p_gt, seq.t_window, walking, length_m=1.5), (20, 20, 20),
                    thickness=0.06)  # dark: the walking direction lies along the grey path
                for tr in framed:
                    self.lines[f"{tr.label} frame"] = self.scene.add_line_segments(
                        f"/frame/{tr.label}", run_view.window_arrows(seq.t, tr.p, seq.t_window, tr.frame_heading),
                        tr.color, thickness=0.05)
            for key, color in [("gt", GT_COLOR)] + [(tr.label, tr.color) for tr in seq.tracks]:
                self.markers[key] = self.scene.add_frame(f"/now/{key}", axes_length=1.5, axes_radius=0.08,
                                                         origin_radius=0.5, origin_color=color)
            self.time_slider.min, self.time_slider.max = float(seq.t[0]), float(seq.t[-1])
            self.time_slider.value = float(seq.t[0])
            self._last_window = None
            if self.camera is not None:  # look at the whole walk from the south, 45 deg down
                lo, hi = seq.p_gt.min(0), seq.p_gt.max(0)
                centre, extent = (lo + hi) / 2, float(max(hi[0] - lo[0], hi[1] - lo[1], 5.0))
                self.camera.up_direction = (0.0, 0.0, 1.0)
                self.camera.position = tuple(float(v) for v in centre + np.array([0.0, -0.9 * extent, 0.9 * extent]))
                self.camera.look_at = tuple(float(v) for v in centre)
            self.drift.show(seq)
            self._refresh_visibility()
            self._update_metrics()
            self.set_time(float(seq.t[0]))

    def _refresh_visibility(self) -> None:
        with self.lock:
            seq, visible = self._seq(), self.visible_models()
            self.lines["gt"].visible = self.markers["gt"].visible = self.gt_cb.value
            if "gt frame" in self.lines:
                self.lines["gt frame"].visible = self.gt_cb.value
            for tr in seq.tracks:
                on = tr.label in visible
                self.lines[tr.label].visible = self.markers[tr.label].visible = on
                if f"{tr.label} frame" in self.lines:
                    self.lines[f"{tr.label} frame"].visible = on
                if tr.label in self.windows:
                    self.windows[tr.label].visible = on
                self.lines[tr.label].colors = (_error_colors(tr.error_m[seq.drawn]) if self.color_by_error.value
                                               else np.asarray(tr.color, np.uint8))
            self._update_plots()

    def _update_plots(self) -> None:
        """Re-drawn on selection and visibility changes only: plotly figures are too heavy to
        rebuild on every slider move (the 3-D markers show the time)."""
        seq, visible = self._seq(), self.visible_models()
        self.pde_time_plot.figure = plots.pde_figure(seq, visible, "time")
        self.pde_dist_plot.figure = plots.pde_figure(seq, visible, "distance")
        self.vel_plot.figure = plots.velocity_figure(seq, visible)
        if self.hold_plot is not None:
            self.hold_plot.figure = plots.hold_figure(seq, visible)
        self.drift.redraw()

    def _update_metrics(self) -> None:
        seq = self._seq()
        head = "| model | ATE | RTE | PDE | ATE eucl. | RTE eucl. | ATE yaw |\n|---|---|---|---|---|---|---|\n"
        yaw = lambda m: "—" if m.get("ate_yaw_aligned_m") is None else f"{m['ate_yaw_aligned_m']:.2f}"  # noqa: E731
        row = lambda label, m: (f"| {label} | {m['ate_m']:.2f} | {m['rte_m']:.2f} | {100 * m['pde']:.1f} % | "  # noqa: E731
                                f"{m['ate_euclid_m']:.2f} | {m['rte_euclid_m']:.2f} | {yaw(m)} |")
        this = "\n".join(row(tr.label, tr.metrics) for tr in seq.tracks)
        split = "\n".join(row(label, m) for label, m in self.data.split_means().items())
        training = [f"{label} is still training: shown with its best checkpoint so far (epoch "
                    f"{run.summary.get('best_epoch')}), scored here in memory" for label, run in
                    zip(self.data.labels, self.data.runs) if run.training]
        for tr in seq.tracks:
            if tr.frame_heading is not None:
                from ckanio.explain.frame_heading import heading_offsets, offset_summary
                f = offset_summary(heading_offsets(seq.v_gt, tr.frame_heading))
                kind = "device heading frame (the phone's heading; " if tr.frame == "device" else "canonical frame ("
                training.append(f"{tr.label}: {kind}thin arrows along its walk; the truth's arrows: the "
                                f"walking direction): its first axis {f['mean_offset_deg']:+.0f}° from the walking "
                                f"direction on average, spread {f['spread_deg']:.0f}° about it on this walk")
        for tr in seq.tracks:
            if tr.hold is not None:
                off = np.degrees(np.abs(np.angle(np.exp(1j * (tr.hold - tr.right_hold)))))
                off = off[np.isfinite(off)]
                if off.size:
                    training.append(f"{tr.label}: walked by heading fusion; its hold is {np.median(off):.0f}° "
                                    f"from the right one (median; 90 % of windows within {np.percentile(off, 90):.0f}°) "
                                    "on this walk: the plot 'heading hold'")
        if self.data.evaluation:
            backends = sorted({str(r.summary.get("backend", "torch")) for r in self.data.runs})
            training.insert(0, f"scores from each run's evaluations/{self.data.evaluation}/ (workbench eval, backend "
                               f"{', '.join(backends)}), not the evaluation training wrote")
        self.metrics_md.content = ("".join(f"*{t}*\n\n" for t in training) +
                                   f"**{seq.name}**\n\n{head}{this}\n\n**whole test split ({len(self.data.sequences)} "
                                   f"sequences, mean)**\n\n{head}{split}\n\nATE/RTE in m: RoNIN element-wise RMSE; "
                                   f"'eucl.': Euclidean RMSE (√2 × in 2-D). PDE: final drift / path length. 'ATE yaw': ATE after the best "
                                   f"rotation about the start point (the demo's real-walk lines; the paths are drawn unrotated).")

    def set_time(self, time_s: float) -> None:
        """Move every marker (and heading frame) to ``time_s`` and highlight the IMU window there."""
        with self.lock:
            seq = self._seq()
            f = seq.frame_at(time_s)
            tracks = [("gt", seq.p_gt)] + [(tr.label, tr.p) for tr in seq.tracks]
            for key, p in tracks:
                a, b = max(f - 10, 0), min(f + 10, len(p) - 1)
                d = p[b] - p[a]
                yaw = float(np.arctan2(d[1], d[0])) if np.linalg.norm(d[:2]) > 1e-6 else 0.0
                self.markers[key].position = tuple(float(v) for v in p[f])
                self.markers[key].wxyz = (float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2)))
            k = seq.window_at(time_s)
            if self._last_window != (seq.name, k):
                self._last_window = (seq.name, k)
                self._update_window(seq, k)

    def _update_window(self, seq: SequenceData, k: int) -> None:
        """The stretch of trajectory the IMU window k covers, drawn thick; and its EKSA map."""
        half = self.data.runs[0].window // 2
        centre = seq.frame_at(float(seq.t_window[k]))
        a, b = max(centre - half, 0), min(centre + half, len(seq.t) - 1)
        for handle in self.windows.values():
            handle.remove()
        self.windows = {}
        visible = self.visible_models()
        for tr in seq.tracks:
            seg = _segments(tr.p[a:b + 1:4]) if b - a >= 8 else _segments(tr.p[a:b + 1])
            self.windows[tr.label] = self.scene.add_line_segments(f"/window/{tr.label}", seg, (255, 215, 0),
                                                                  thickness=0.25, visible=tr.label in visible)
        if seq.features is not None:
            s0 = int(seq.window_start[k])
            w = self.data.runs[0].window
            self.imu_plot.figure = plots.set_imu_window(
                self._imu_fig, seq.t_features[s0:s0 + w], seq.features[s0:s0 + w],
                f"IMU window {k} under the slider (model input, world frame)")
        self._update_eksa(seq, k)
        self.attribution.window_changed()

    def _update_eksa(self, seq: SequenceData, k: int) -> None:
        if self.act_model is None:
            return
        run = self._run()
        if seq.features is None or getattr(run.model, "eksa", None) is None:
            self.eksa_md.content = f"*{self.act_model.value} has no EKSA map to show*"
            return
        pred = run.predictions[seq.name]
        maps = run_view.eksa_maps(run.model, run.window_input(seq.name, k))
        err = float(np.linalg.norm(pred["v_pred"][k] - pred["v_gt"][k]))
        kernel = run.model.eksa.kernel
        stats = attention_stats.summarize(maps[0])
        self.eksa_diagnostic = attention_stats.label(stats)
        self.eksa_md.content = (f"EKSA ({kernel}) of window {k} (t = {seq.t_window[k]:.2f} s, velocity error "
                                f"{err:.2f} m/s); rows are queries, normalised to sum to 1.  \n"
                                f"**{self.eksa_diagnostic}**")
        self.eksa_plot.figure = plots.set_eksa(self._eksa_fig, *maps, title=f"{self.act_model.value}: window {k}",
                                               kernel=kernel, diagnostic=attention_stats.short_label(stats))

    def _model_changed(self) -> None:
        self.act_layer.options = self._layer_names(self.act_model.value)
        self._sync_channel_slider()
        self._update_activation()
        self._last_window = None
        self.set_time(float(self.time_slider.value))

    def _n_epochs(self, label: str) -> int:
        snap = self.data.runs[self.data.labels.index(label)].snapshots
        return 0 if snap is None else len(snap["epoch"])

    def _update_activation(self) -> None:
        n = self._n_epochs(self.act_model.value)
        self.act_epoch.visible = n > 0
        if n and self.act_epoch.max != max(n, 2):
            self.act_epoch.max = max(n, 2)
        epoch = int(self.act_epoch.value) - 1 if n else None
        self.act_plot.figure = plots.activation_figure(self._run(), self.act_layer.value, int(self.act_channel.value),
                                                       epoch)

    # ---- playback ----------------------------------------------------------------------------
    # One play loop per session, started with the session and ended by close(); the button only
    # sets or clears ``_play`` (a threading.Event), so clicks however quick never start a second
    # loop (which would play at double speed).
    @property
    def playing(self) -> bool:
        return self._play.is_set()

    def toggle_play(self) -> None:
        with self._play_lock:
            if self._play.is_set():
                self._play.clear()
            else:
                self._play.set()

    def _play_loop(self) -> None:
        self.play_loops_started += 1
        while not self._closed.is_set():
            if not self._play.wait(timeout=0.2):
                continue
            last = time.monotonic()
            while self._play.is_set() and not self._closed.is_set():
                time.sleep(0.1)
                now = time.monotonic()
                t = float(self.time_slider.value) + (now - last) * float(self.speed.value)
                last = now
                self.play_steps += 1
                if t >= self.time_slider.max:
                    t = float(self.time_slider.max)
                    self._play.clear()
                self.time_slider.value = t  # fires set_time through the slider's callback

    def close(self) -> None:
        self._closed.set()
        self._play.clear()
