"""The layout embedded in every recording: one tab per test sequence (3-D scene, top-down view,
error and PDE plots, velocity (and a heading-fused run's hold), IMU, metrics), then one tab per model (Chebyshev activation
shapes, EKSA maps, training health), all models side by side in the same views."""

from __future__ import annotations

from ckanio.models.layers.chebykan import chebykan_layers

MAX_SEQUENCE_TABS = 12
"""More sequences than this stay in the recording but get no tab of their own."""


def _sequence_tab(rrb, seq: str, fused: bool = False):
    """``fused``: a run walked by heading fusion is among them: its hold beside the velocity."""
    velocity = rrb.TimeSeriesView(origin=f"/{seq}/velocity", name="velocity GT vs predicted (m/s)")
    if fused:
        velocity = rrb.Tabs(velocity, rrb.TimeSeriesView(origin=f"/{seq}/hold",
                                                         name="heading hold (deg): the run's and the right one"))
    return rrb.Horizontal(
        rrb.Vertical(rrb.Spatial3DView(origin=f"/{seq}/world", name="3-D (world, z up)"),
                     rrb.Spatial2DView(origin=f"/{seq}/topdown", name="top-down (x right, y up)")),
        rrb.Vertical(rrb.TimeSeriesView(origin=f"/{seq}/error", name="position error (m)"),
                     rrb.TimeSeriesView(origin=f"/{seq}/pde_time", name="PDE over time (m/m)"),
                     rrb.BarChartView(origin=f"/{seq}/pde_distance", name="PDE (%) over distance (m)")),
        rrb.Vertical(velocity,
                     rrb.Tabs(rrb.TimeSeriesView(origin=f"/{seq}/imu/device", name="raw IMU (device frame)"),
                              rrb.TimeSeriesView(origin=f"/{seq}/imu/world", name="model input (world frame)")),
                     rrb.Horizontal(rrb.TextDocumentView(origin=f"/{seq}/metrics", name="metrics"),
                                    rrb.BarChartView(origin=f"/{seq}/metrics_bar/ate_m", name="ATE (m) per model"))),
        name=seq,
    )


def _model_tab(rrb, label: str, run, seqs: list[str]):
    from workbench import run_view

    from workbench.rerun.health import health_views

    layers = [name for name, _ in chebykan_layers(run.model)]
    health = [health_views(rrb, label)] if run.health is not None else []
    if not layers:  # a baseline: its training health alone
        return rrb.Horizontal(*health, name=f"model: {label}")
    curves = [rrb.Spatial2DView(origin=f"/model/{label}/chebykan/{name}", name=f"phi(x) {name or 'layer'}")
              for name in layers]
    curves.append(rrb.Spatial2DView(origin=f"/model/{label}/chebykan/basis", name="basis T_0..T_n(tanh x)"))
    parts = [rrb.Grid(*curves, name="Chebyshev activations"),
             rrb.Grid(*[rrb.TensorView(origin=f"/model/{label}/chebykan/{name}/importance",
                                       name=f"edge importance {name} (output x input)") for name in layers],
                      name="edge importance")]
    if (run.path / "epochs.h5").is_file():  # the epoch timeline (ckanio/explain/kan/snapshots.py)
        parts.append(rrb.Vertical(
            rrb.TimeSeriesView(origin=f"/model/{label}/training", name="losses per epoch"),
            *[rrb.Spatial2DView(origin=f"/model/{label}/epochs/{name}/curves", name=f"phi(x) {name} at the epoch")
              for name in layers[:2]], name="over training"))
    if getattr(run.model, "eksa", None) is not None and seqs:
        pred = run.predictions[seqs[0]]
        k = run_view.chosen_windows(pred)[-1]
        parts.append(rrb.Vertical(
            rrb.TensorView(origin=f"/model/{label}/eksa/{seqs[0]}/w{k:05d}/approx", name=f"EKSA f_Q f_K^T ({seqs[0]} w{k})"),
            rrb.TensorView(origin=f"/model/{label}/eksa/{seqs[0]}/w{k:05d}/exact", name="exact exp(rho^2)")))
    return rrb.Horizontal(*parts, *health, name=f"model: {label}")


def build_blueprint(seqs: list[str], labels: list[str], runs):
    import rerun.blueprint as rrb

    tabs = [_sequence_tab(rrb, s, any("heading_hold" in run.predictions.get(s, {}) for run in runs))
            for s in seqs[:MAX_SEQUENCE_TABS]]
    tabs += [_model_tab(rrb, label, run, seqs) for label, run in zip(labels, runs)
             if chebykan_layers(run.model) or getattr(run, "health", None) is not None]
    return rrb.Blueprint(rrb.Tabs(*tabs), rrb.TimePanel(state="expanded"), collapse_panels=False)
