"""The viewer's "Training health" folder: per run with a RUN/health.h5, the verdicts (ckanio/explain/health.py),
the loss over the recorded steps, and one metric per layer over steps as a heatmap (a dropdown picks the metric)."""

from __future__ import annotations

from ckanio.explain.health import verdicts
from workbench.figures import health_plots


class HealthPanel:
    def __init__(self, session) -> None:
        self.s, gui = session, session.gui
        data = session.data
        self.labels = [l for l, r in zip(data.labels, data.runs) if r.health is not None and len(r.health["step"])]
        with gui.add_folder("Training health", expand_by_default=False):
            if not self.labels:
                self.md = gui.add_markdown("*No training-health record: these runs were trained before it existed, "
                                           "or with --health-every 0.*")
                self.model_dd = None
                return
            self.model_dd = gui.add_dropdown("run", self.labels)
            self.metric_dd = gui.add_dropdown("metric", list(health_plots.METRICS))
            self.md = gui.add_markdown("")
            self.loss_plot = gui.add_plotly(self._loss(), aspect=0.7)
            self.heat_plot = gui.add_plotly(self._heat(), aspect=1.0)
        self.model_dd.on_update(lambda _: self.show())
        self.metric_dd.on_update(lambda _: self._redraw_heat())
        self.show()

    def _run(self):
        return self.s.data.runs[self.s.data.labels.index(self.model_dd.value)]

    def _loss(self):
        run = self._run()
        return health_plots.loss_figure(run.health, run.epochs, run.steps_per_epoch)

    def _heat(self):
        return health_plots.heatmap_figure(self._run().health, self.metric_dd.value)

    def _redraw_heat(self) -> None:
        self.heat_plot.figure = self._heat()

    def show(self) -> None:
        if self.model_dd is None:
            return
        h = self._run().health
        self.md.content = (f"**{self.model_dd.value}**: {len(h['step'])} records, every {h['every']} steps\n\n"
                           + "\n".join(f"- {line}" for line in verdicts(h)))
        self.loss_plot.figure = self._loss()
        self._redraw_heat()
