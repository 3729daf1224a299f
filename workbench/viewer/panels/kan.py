"""The viewer's "KAN graph" folder: per model and ChebyKAN layer, the pykan-style network graph
(narrow layers: every edge drawn with its opacity by importance and a tiny curve of its
activation) or the importance heatmap (wide layers); an edge picked from the most important ones
(or by its output/input channels) shows its activation, basis terms c_i T_i, the inputs it sees
and its best symbolic fit. Importance comes from the run's kan_edges.h5 (`workbench inspect`,
validation windows) where present, else from up to 256 test windows, computed once per model."""

from __future__ import annotations

import numpy as np

from ckanio.explain.attribution import CHANNELS
from ckanio.explain.kan.edges import fit_symbolic
from ckanio.explain.kan.inspection import KanEdges
from ckanio.models.layers.chebykan import chebykan_layers
from workbench.figures import kan_plots

GRAPH_MAX_IN = 8
N_SYMBOLIC = 5


class KanGraphPanel:
    def __init__(self, session) -> None:
        self.s, gui = session, session.gui
        self.cache: dict[str, KanEdges] = {}
        self.labels = session.kan_labels
        with gui.add_folder("KAN graph", expand_by_default=False):
            if not self.labels:
                self.md = gui.add_markdown("*No learnable activations: none of these models has Chebyshev-KAN layers.*")
                self.model_dd = None
                return
            self.model_dd = gui.add_dropdown("model ", self.labels)
            self.layer_dd = gui.add_dropdown("layer", self._layer_names())
            self.md = gui.add_markdown("")
            self.graph = gui.add_plotly(kan_plots.heatmap_figure(np.zeros((2, 2)), ""), aspect=0.8)
            self.edge_dd = gui.add_dropdown("edge (most important)", ["-"])
            self.out_sl = gui.add_slider("output channel", 0, 1, 1, 0)
            self.in_sl = gui.add_slider("input channel ", 0, 1, 1, 0)
            self.formula = gui.add_markdown("")
            self.symbolic_md = gui.add_markdown("")
            self.edge_plot = gui.add_plotly(kan_plots.heatmap_figure(np.zeros((2, 2)), ""), aspect=0.7)
        self.model_dd.on_update(lambda _: (self._set_layers(), self.show_layer()))
        self.layer_dd.on_update(lambda _: self.show_layer())
        self.edge_dd.on_update(lambda _: self._edge_picked())
        self.out_sl.on_update(lambda _: self.show_edge())
        self.in_sl.on_update(lambda _: self.show_edge())
        self._busy = False
        self.show_layer()

    def _run(self):
        return self.s.data.runs[self.s.data.labels.index(self.model_dd.value)]

    def _layer_names(self) -> list[str]:
        return [n for n, _ in chebykan_layers(self._run().model)]

    def _set_layers(self) -> None:
        self.layer_dd.options = self._layer_names()

    def edges(self) -> KanEdges:
        label = self.model_dd.value
        if label not in self.cache:
            run = self._run()
            self.cache[label] = KanEdges.of_run(run.path, run.model, run.predictions, run.window)
        return self.cache[label]

    def show_layer(self) -> None:
        e, name = self.edges(), self.layer_dd.value
        layer, s = e.layers[name], e.scores[name]
        lo, hi = np.percentile(e.inputs[name], [1, 99], axis=1)
        title = f"{self.model_dd.value} {name}: {s.shape[1]} -> {s.shape[0]}"
        self.graph.figure = (kan_plots.graph_figure(layer, s, lo, hi, title, list(CHANNELS) if s.shape[1] == 6 else None)
                             if s.shape[1] <= GRAPH_MAX_IN else kan_plots.heatmap_figure(s, title + " edge importance"))
        self.md.content = (f"Importance of edge o<-c: the std of its activation φ over the inputs it sees "
                           f"({e.source}); mean {s.mean():.3g}, max {s.max():.3g}.")
        top = e.top(name)
        self.symbolic_md.content = self._symbolic_table(e, name, top[:N_SYMBOLIC])
        self._busy = True
        self.out_sl.max, self.in_sl.max = s.shape[0] - 1, s.shape[1] - 1
        self.edge_dd.options = [f"{o}<-{c}  ({v:.3g})" for o, c, v in top]
        self.edge_dd.value = self.edge_dd.options[0]
        self._busy = False
        self._edge_picked()

    @staticmethod
    def _symbolic_table(e: KanEdges, name: str, top) -> str:
        from ckanio.explain.kan.edges import edge_curve
        rows = [f"**Symbolic fits, the {len(top)} most important edges of {name}** (a·f(b·x+c)+d on each edge's "
                "1-99 % input range)", "", "| edge | importance | best fit | R² |", "|---|---|---|---|"]
        for o, c, v in top:
            lo, hi = np.percentile(e.inputs[name][c], [1, 99])
            grid = np.linspace(lo, hi, 200)
            fit = fit_symbolic(grid, edge_curve(e.layers[name], o, c, grid))
            rows.append(f"| {o}<-{c} | {v:.3g} | {fit.formula()} | {fit.r2:.3f} |")
        return "\n".join(rows)

    def _edge_picked(self) -> None:
        if self._busy or "<-" not in self.edge_dd.value:
            return
        o, c = (int(v) for v in self.edge_dd.value.split()[0].split("<-"))
        self._busy = True
        self.out_sl.value, self.in_sl.value = o, c
        self._busy = False
        self.show_edge()

    def show_edge(self) -> None:
        if self._busy:
            return
        e, name = self.edges(), self.layer_dd.value
        o, c = int(self.out_sl.value), int(self.in_sl.value)
        x = e.inputs[name][c]
        lo, hi = np.percentile(x, [1, 99])
        grid = np.linspace(lo, hi, 200)
        from ckanio.explain.kan.edges import edge_curve
        fit = fit_symbolic(grid, edge_curve(e.layers[name], o, c, grid))
        self.formula.content = (f"edge {o}<-{c}: importance {e.scores[name][o, c]:.3g}; best fit on the inputs' "
                                f"1-99 % range: **{fit.formula()}** (R² {fit.r2:.3f})")
        self.edge_plot.figure = kan_plots.edge_figure(e.layers[name], o, c, x, f"{self.model_dd.value} {name}: "
                                                                             f"edge {o}<-{c}")
