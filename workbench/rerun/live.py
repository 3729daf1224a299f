"""``workbench train --live``: the training streamed to a Rerun viewer while it runs.

Per epoch (timeline ``epoch``): /training/{train_loss,val_loss,lr} scalars, every ChebyKAN layer's
mean activation curves (/model/chebykan/<layer>/learned, as in the recordings) and one validation
walk's predicted trajectory beside its ground truth (/validation/<walk>/{gt,pred}, top-down, and
its ATE); the training-health rows recorded during the epoch (/health/..., timeline ``step``;
workbench/rerun/health.py). Targets: the bundled web viewer served on 127.0.0.1 (its URL printed; stopped with the
command), ``--connect URL`` (a running viewer's gRPC address, e.g. rerun+http://127.0.0.1:9876/proxy),
or ``save=PATH`` (a file sink, for tests). The blueprint is the recordings' style: one view each.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ckanio.models.layers.chebykan import chebykan_layers
from workbench import run_view
from workbench.figures.colors import GT_COLOR, model_color


def _blueprint(walk: str, layers: list[str]):
    import rerun.blueprint as rrb
    curves = [rrb.Spatial2DView(origin=f"/model/chebykan/{n}", name=f"phi(x) {n}") for n in layers[:3]]
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(rrb.TimeSeriesView(origin="/training/loss", name="training and validation loss"),
                     rrb.TimeSeriesView(origin="/training/lr", name="learning rate")),
        rrb.Spatial2DView(origin=f"/validation/{walk}", name=f"validation walk {walk} (top-down, north up)"),
        *([rrb.Vertical(*curves, name="activations")] if curves else []),
        rrb.Vertical(rrb.TimeSeriesView(origin="/health/log10_update_ratio", name="log10 update/weight per layer"),
                     rrb.TimeSeriesView(origin="/health/saturation", name="tanh saturation per KAN layer"),
                     rrb.TextDocumentView(origin="/health/verdicts", name="training health"), name="health")),
        rrb.TimePanel(state="expanded"), collapse_panels=False)


class LiveStream:
    """The observer ckanio.engine.execute.run_experiment tells about every epoch."""

    def __init__(self, connect: str | None = None, save: Path | None = None, host: str = "127.0.0.1") -> None:
        """Neither ``connect`` nor ``save``: serve the bundled web viewer on ``host``."""
        import rerun as rr
        self.rr, self.connect, self.save, self.host = rr, connect, save, host
        self.rec = rr.RecordingStream("ckanio-live")
        self.viewer = None
        self.url: str | None = None
        self.epochs_logged: list[int] = []
        self.health_steps = 0
        self.run_dir: Path | None = None

    def start(self, plan) -> None:
        from ckanio.data.windows import WindowSet
        self.run_dir = Path(plan.run_dir)
        self.walk = plan.parts["val"][0]
        self.windows = WindowSet([self.walk], plan.cfg.windows)
        layers = [n for n, _ in chebykan_layers(plan.model)]
        blueprint = _blueprint(self.walk.name, layers)
        if self.save is not None:
            self.rec.save(str(self.save), default_blueprint=blueprint)
        elif self.connect:
            self.rec.connect_grpc(self.connect, default_blueprint=blueprint)
        else:
            from workbench.rerun.web_viewer import LiveWebViewer
            self.viewer = LiveWebViewer(self.host).start()
            self.url = self.viewer.url
            self.rec.connect_grpc(self.viewer.grpc_url, default_blueprint=blueprint)
            print(f"live: the Rerun web viewer is at {self.url}", flush=True)
        rr, base = self.rr, f"/validation/{self.walk.name}"
        p = self.walk.p_world[:, :2]
        self.rec.log(f"{base}/gt", rr.LineStrips2D([np.stack([p[:, 0], -p[:, 1]], 1).astype(np.float32)],
                                                   colors=[GT_COLOR], radii=[0.05]), static=True)
        for key in ("train_loss", "val_loss"):
            self.rec.log(f"/training/loss/{key}", rr.SeriesLines(names=[key]), static=True)

    @torch.no_grad()
    def epoch(self, epoch: int, row: dict, model: torch.nn.Module) -> None:
        from ckanio.eval.evaluate import sequence_result
        from ckanio.eval.predict import predict
        rr = self.rr
        self.rec.set_time("epoch", sequence=int(epoch))
        self.rec.log("/training/loss/train_loss", rr.Scalars(float(row["train_loss"])))
        self.rec.log("/training/loss/val_loss", rr.Scalars(float(row["val_loss"])))
        self.rec.log("/training/lr", rr.Scalars(float(row["lr"])))
        was = model.training
        res = sequence_result(self.walk, self.windows, predict(model, self.windows))
        model.train(was)
        p = res["p_pred"]
        self.rec.log(f"/validation/{self.walk.name}/pred",
                     rr.LineStrips2D([np.stack([p[:, 0], -p[:, 1]], 1).astype(np.float32)], colors=[model_color(0)],
                                     radii=[0.05]))
        self.rec.log(f"/validation/{self.walk.name}/ate_m", rr.Scalars(float(res["metrics"]["ate_m"])))
        x = run_view.x_grid()
        for name, layer in chebykan_layers(model):
            learned = run_view.activation_curves(layer, x)["mean"]
            self.rec.log(f"/model/chebykan/{name}/learned",
                         rr.LineStrips2D([np.stack([x, -c], 1).astype(np.float32) for c in learned], radii=[0.02]))
        self._log_health()
        self.rec.flush()
        self.epochs_logged.append(int(epoch))

    def _log_health(self) -> None:
        """The health rows the trainer wrote since the last epoch (RUN/health.h5 is written before ``epoch``)."""
        from ckanio.explain.health import read_health
        from workbench.rerun.health import log_health_rows, verdict_document
        h = read_health(self.run_dir) if self.run_dir is not None else None
        if h is None:
            return
        new = np.flatnonzero(h["step"] > self.health_steps)
        if len(new):
            log_health_rows(self.rec, self.rr, h, "/health", slice(int(new[0]), None))
            self.health_steps = int(h["step"][-1])
            self.rec.log("/health/verdicts", verdict_document(self.rr, h))

    def close(self) -> None:
        try:
            self.rec.flush()
            self.rec.disconnect()
        finally:
            if self.viewer is not None:
                self.viewer.stop()
                self.viewer = None
