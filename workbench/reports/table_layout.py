"""Table 1's layout as data: ``Table`` (rows in the comparison and ablation blocks, ATE and RTE per
column, marks, notes, spreads and intervals) and ``build``, which arranges a long frame of cell
metrics in it and marks the best cells. Rendering is in table1.py, interval marks in
table_intervals.py; both import this module, neither imports the other."""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

CONVENTION = "ATE / RTE in metres, RoNIN element-wise RMSE (sqrt of the mean over x and y), RTE over 60 s windows"
METRICS = ("ate_m", "rte_m")


@dataclass
class Table:
    title: str
    columns: list[str]
    bases: dict[str, str]                       # w/o-gravity column -> its with-gravity column
    rows: list[tuple[str, str]]                 # (block, label)
    values: dict[tuple[str, str, str], float]   # (label, column, metric) -> value
    marks: dict[tuple[str, str, str], str] = field(default_factory=dict)  # "best" / "better" / "up" / "down"
    notes: list[str] = field(default_factory=list)
    spread: dict[tuple[str, str, str], tuple[float, float, int]] = field(default_factory=dict)  # min, max, seeds
    ci: dict[tuple[str, str, str], float] = field(default_factory=dict)  # half-width of the mean's 95 % CI
    show_ci: bool = False

    def text(self, label: str, col: str, metric: str) -> str:
        v = self.values.get((label, col, metric))
        if v is None:
            return "-"
        arrow = {"up": "↑", "down": "↓", "tie": "≈"}.get(self.marks.get((label, col, metric, "arrow")), "")
        half = self.ci.get((label, col, metric))
        ci = f" ± {half:.3f}" if self.show_ci and half is not None else ""
        tie = " (tie)" if self.marks.get((label, col, metric)) == "tie" else ""
        return f"{v:.3f}{ci}{arrow}{tie}"

    def cells(self, label: str, styles: dict, escape=str) -> list[str]:
        """The row's ATE, RTE per column, each wrapped by ``styles[mark]`` (a format string;
        the key None for unmarked cells)."""
        return [styles.get(self.marks.get((label, c, m)), styles[None]).format(escape(self.text(label, c, m)))
                for c in self.columns for m in METRICS]


def build(df: pd.DataFrame, title: str, notes: list[str] | None = None) -> Table:
    """Arrange a long frame in Table 1's layout and mark it."""
    columns = list(dict.fromkeys(df["dataset"]))
    bases = {c: b for c, b in zip(df["dataset"], df["base"]) if isinstance(b, str)}
    columns = [c for c in columns if c not in bases] + [c for c in columns if c in bases]
    comparison = [m for m in dict.fromkeys(df.loc[df.block == "comparison", "method"])]
    ablation = [m for m in dict.fromkeys(df.loc[df.block == "ablation", "method"])]
    grouped = df.groupby(["method", "dataset"], sort=False)[list(METRICS)]
    mean, lo, hi, n = grouped.mean(), grouped.min(), grouped.max(), grouped.count()
    values = {(meth, col, m): float(mean.loc[(meth, col), m]) for meth, col in mean.index for m in METRICS}
    spread = {(meth, col, m): (float(lo.loc[(meth, col), m]), float(hi.loc[(meth, col), m]), int(n.loc[(meth, col), m]))
              for meth, col in mean.index for m in METRICS}
    rows = [("comparison", m) for m in comparison]
    if ablation and "CKANIO" in comparison:
        for col in columns:
            for m in METRICS:
                if ("CKANIO", col, m) in values and col not in bases:
                    values[("Full CKANIO", col, m)] = values[("CKANIO", col, m)]
        rows += [("ablation", m) for m in ablation] + [("ablation", "Full CKANIO")]
    t = Table(title, columns, bases, rows, values, notes=list(notes or []), spread=spread)
    for col in columns:
        for m in METRICS:
            for block in ("comparison", "ablation"):
                cands = [(values[(lab, col, m)], lab) for b, lab in rows if b == block and (lab, col, m) in values]
                if len(cands) > 1:
                    t.marks[(min(cands)[1], col, m)] = "best" if block == "comparison" else "better"
            if col in bases:
                for _, lab in rows:
                    v, ref = values.get((lab, col, m)), values.get((lab, bases[col], m))
                    if v is not None and ref is not None and v != ref:
                        t.marks[(lab, col, m, "arrow")] = "up" if v > ref else "down"
    return t
