"""Table 1 with intervals: marks only where the paired 95 % interval excludes equality.

    apply_intervals(table, rows_frame, scores) -> the same Table, re-marked, with per-cell CIs

``scores`` are the per-walk metrics of every cell and seed (ckanio.study.comparison.collect). Rules:
- bold ("best"), underline ("better" in the ablation block): the lowest mean of a block, only if
  its ratio to every other method of the block has a paired 95 % CI below 1; otherwise the
  lowest cell is marked "tie";
- the w/o-gravity arrows ↑/↓: only if the CI of (w/o gravity / with gravity, same method, same
  walks) excludes 1; otherwise "≈";
- every cell gets the half-width of its mean's 95 % interval (shown with ``--ci``: mean ± half).
"""

from __future__ import annotations

from ckanio.study.stats import mean_interval, paired_ratio
from workbench.reports.table_layout import METRICS, Table

RULE = ("bold/underlined: the lowest mean of its block whose paired 95 % interval of the ratio to every "
        "other method of the block excludes 1 (t interval on the log ratio, walks and seeds crossed; "
        "ckanio/study/stats.py; a verdict needs 3 seeds); (tie): lowest, not separable; "
        "↑/↓ only where the interval of w/o gravity / with gravity excludes 1, ≈ otherwise")


def apply_intervals(t: Table, df, scores: dict) -> Table:
    model_of = dict(zip(df["method"], df["model"]))
    model_of["Full CKANIO"] = model_of.get("CKANIO", "ckanio")
    get = lambda label, col: scores.get((model_of.get(label), col))  # noqa: E731
    for key in [k for k in t.marks if len(k) == 3]:
        del t.marks[key]
    for col in t.columns:
        for m in METRICS:
            for block, good in (("comparison", "best"), ("ablation", "better")):
                labels = [lab for b, lab in t.rows if b == block and (lab, col, m) in t.values and get(lab, col)]
                if len(labels) < 2:
                    continue
                low = min(labels, key=lambda lab: t.values[(lab, col, m)])
                a = get(low, col).array(m)[1]
                separable = all(paired_ratio(a, get(o, col).array(m)[1]).verdict == "win"
                                for o in labels if o != low and model_of.get(o) != model_of.get(low))
                t.marks[(low, col, m)] = good if separable else "tie"
            for _, lab in t.rows:
                s = get(lab, col)
                if s is None or (lab, col, m) not in t.values:
                    continue
                mean, lo, hi = mean_interval(s.array(m)[1])
                t.ci[(lab, col, m)] = (hi - lo) / 2
                if col in t.bases and (lab, col, m, "arrow") in t.marks:
                    ref = get(lab, t.bases[col])
                    if ref is not None and ref.walks == s.walks:
                        c = paired_ratio(s.array(m)[1], ref.array(m)[1])
                        t.marks[(lab, col, m, "arrow")] = {"loss": "up", "win": "down"}.get(c.verdict, "tie")
    n_seeds = max((len(s.by_seed) for s in scores.values()), default=0)
    n_walks = sorted({len(s.walks) for s in scores.values()})
    t.notes.append(RULE + f"; {n_seeds} seed(s), {', '.join(map(str, n_walks))} test walks per column")
    return t
