"""``workbench inspect RUN [--symbolic] [--prune]``: edge importance of every Chebyshev-KAN layer
(written to RUN/kan_edges.h5), the model's input-channel importance against a channel ablation,
symbolic fits of the most important edges (Markdown), and the pruning curve (RUN/pruning.csv)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro


@dataclass
class InspectArgs:
    """Inside the KAN: edge importance of every Chebyshev-KAN layer of the run's best model (into RUN/kan_edges.h5),
    input-channel importance against an ablation, and optionally symbolic fits of the most important edges and
    the pruning curve."""
    run: tyro.conf.Positional[Annotated[Path, tyro.conf.arg(metavar="RUN")]]
    """Run folder."""
    symbolic: bool = False
    """Fit a*f(b*x+c)+d to the most important edges (Markdown)."""
    top: int = 3
    """Edges per layer for --symbolic."""
    prune: bool = False
    """Velocity RMSE against the fraction of edges zeroed (RUN/pruning.csv)."""

    def __call__(self) -> int:
        from ckanio.explain.attribution import CHANNELS
        from ckanio.explain.kan.inspection import inspect_run, write_edges
        from ckanio.storage.atomic import atomic_write_csv
        from ckanio.storage.run_folder import read_config

        read_config(self.run)  # one clear error for a folder that is not a run
        ins = inspect_run(self.run, symbolic_k=self.top if self.symbolic else 0, prune=self.prune)
        path = write_edges(self.run, ins)
        print(f"edge importance from {ins.windows} windows ({ins.source}); std of each edge's activation over its inputs")
        print("\n| layer | edges | mean | max | 3 most important (out<-in) |\n|---|---|---|---|---|")
        for name, s in ins.layers.items():
            top = sorted(((float(s[o, c]), o, c) for o in range(s.shape[0]) for c in range(s.shape[1])), reverse=True)[:3]
            print(f"| {name} | {s.shape[0]}x{s.shape[1]} | {s.mean():.3g} | {s.max():.3g} | "
                  + ", ".join(f"{o}<-{c} ({v:.3g})" for v, o, c in top) + " |")
        print("\n| input channel | importance (stem) | ablation: velocity RMSE increase (m/s) |\n|---|---|---|")
        for name, imp, inc in zip(CHANNELS, ins.channel_importance, ins.ablation_increase):
            print(f"| {name} | {imp:.3g} | {inc:+.4f} |")
        print(f"\nSpearman rank correlation, importance vs ablation: {ins.spearman:.2f}")
        if ins.symbolic:
            print(f"\n### Symbolic fits of the {self.top} most important edges per layer\n\n"
                  "| layer | edge (out<-in) | importance | best fit | R² |\n|---|---|---|---|---|")
            for r in ins.symbolic:
                print(f"| {r['layer']} | {r['out']}<-{r['in']} | {r['importance']:.3g} | {r['formula']} | {r['r2']:.3f} |")
        if ins.pruning:
            atomic_write_csv(Path(self.run) / "pruning.csv", ins.pruning)
            print("\n| edges pruned | velocity RMSE (m/s) |\n|---|---|")
            for r in ins.pruning:
                print(f"| {r['fraction_pruned']:.0%} | {r['velocity_rmse_m_s']:.4f} |")
            print(f"\nwrote {Path(self.run) / 'pruning.csv'}")
        print(f"wrote {path}")
        return 0
