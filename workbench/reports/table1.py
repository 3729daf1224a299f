"""Table 1 of a matrix (``workbench reproduce``) in the paper's layout, and the paper's own.

    DIR/<column>/<method>/metrics.json -> long frame (method, dataset, ATE, RTE, ...) -> Table
    -> Markdown / CSV / LaTeX / HTML (+ plotly bars)

Layout (../shared/paper/ckanio.tex, Table 1): one row per method, ATE and RTE per dataset; the
comparison block (best per column in bold), the w/o-gravity columns with arrows (↑ error
increased, ↓ decreased, relative to the same method on the with-gravity column), and the
ablation block "CKANIO (w/o EKSA)" vs "Full CKANIO" (the better one underlined).
Metric convention: the RoNIN element-wise forms (ate_m, rte_m), like the paper's baselines.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import pandas as pd

from ckanio.models.registry import display_name
from ckanio.storage.run_folder import METRICS_JSON, evaluation_dir, read_json
from ckanio.study.matrix import MatrixConfig, cell_dir, is_ablation
from ckanio.utils.errors import RunError
from workbench.reports.table_layout import CONVENTION, METRICS, Table, build  # noqa: F401  (re-exported)


def collect(out: Path, evaluation: str | None = None) -> tuple[pd.DataFrame, MatrixConfig]:
    """One row per finished cell: method (display name), model, dataset, ate_m, rte_m, pde, seconds. The scores are
    the evaluation training wrote or, with ``evaluation``, every finished cell's RUN/evaluations/<evaluation>/."""
    out = Path(out)
    cfg = MatrixConfig.from_dict(read_json(out / "matrix.json"))
    rows = []
    for col in cfg.columns:
        for method in cfg.methods:
            path = cell_dir(out, col, method) / METRICS_JSON
            if not path.is_file():
                continue
            own = read_json(path)
            s = read_json(evaluation_dir(path.parent, evaluation) / METRICS_JSON) if evaluation else own
            config = read_json(path.parent / "config.json")
            rows.append({"method": display_name(method), "model": method, "dataset": col.name,
                         "base": col.base, "ate_m": s["mean"]["ate_m"], "rte_m": s["mean"]["rte_m"],
                         "pde": s["mean"]["pde"], "n_test": s["n_sequences"], "loss": config["train"].get("loss", "mse"),
                         "protocol": config["train"].get("protocol", "window"),
                         "seed": config["seed"], "backend": s.get("backend", "torch"),
                         "wall_seconds": own.get("wall_seconds", float("nan")),
                         "block": "ablation" if is_ablation(method) else "comparison"})
    if not rows:
        raise RunError(out, "holds no finished cells (run `workbench reproduce --out DIR` first)")
    return pd.DataFrame(rows), cfg


def collect_many(dirs: list[Path], evaluation: str | None = None) -> tuple[pd.DataFrame, MatrixConfig]:
    """Several matrices of the same settings but the training seed (``reproduce --seed``), stacked. Matrices
    that differ in any other setting hold other methods (a method is a configuration,
    ckanio/study/identity.py): refused here, compared with `workbench compare`."""
    from ckanio.study.identity import differing, matrix_settings
    frames, cfgs = zip(*(collect(d, evaluation) for d in dirs))
    first = cfgs[0]
    first_settings = matrix_settings(read_json(Path(dirs[0]) / "matrix.json"))
    for d, cfg in zip(dirs[1:], cfgs[1:]):
        if ([c.name for c in cfg.columns], cfg.methods, cfg.split_seed) != ([c.name for c in first.columns], first.methods, first.split_seed):
            raise RunError(Path(d) / "matrix.json", f"holds other columns, methods or split than {dirs[0]}; "
                           "only matrices that differ in --seed can be averaged")
        other = differing([first_settings, matrix_settings(read_json(Path(d) / "matrix.json"))])
        if other:
            raise RunError(Path(d) / "matrix.json", f"differs from {dirs[0]} in {', '.join(other)}, not only in the "
                           "seed: its cells are other methods; compare them with `workbench compare`")
    return pd.concat(frames, ignore_index=True), first


def per_walk_scores(dirs: list[Path], evaluation: str | None = None) -> dict | None:
    """ckanio.study.comparison.collect of the matrices, or None when it cannot be read (no per-walk scores)."""
    from ckanio.study.comparison import collect as collect_scores
    from ckanio.utils.errors import CkanioError
    try:
        return collect_scores(dirs, evaluation=evaluation)
    except CkanioError:
        return None


def paper_frame(path: Path) -> pd.DataFrame:
    """../shared/paper/table1.csv as the same long frame (the w/o-gravity column's base is TLIO)."""
    path = Path(path)
    if not path.is_file():
        raise RunError(path, "paper table not found")
    df = pd.read_csv(path)
    missing = {"method", "dataset", "ate_m", "rte_m", "block"} - set(df.columns)
    if missing:
        raise RunError(path, f"lacks column(s) {', '.join(sorted(missing))}")
    df["base"] = df["dataset"].str.extract(r"^(.*) \(w/o gravity\)$")[0]
    df["block"] = df["block"].replace({"gravity": "comparison"})
    return df


def to_markdown(t: Table) -> str:
    head = "| Method | " + " | ".join(f"{c} ATE | {c} RTE" for c in t.columns) + " |"
    lines = [f"**{t.title}**", "", head, "|" + "---|" * (1 + 2 * len(t.columns))]
    block = None
    for b, lab in t.rows:
        if block is not None and b != block:
            lines.append("| *ablation* |" + " |" * (2 * len(t.columns)))
        block = b
        lines.append(f"| {lab} | " + " | ".join(t.cells(lab, {"best": "**{}**", "better": "<u>{}</u>", None: "{}"})) + " |")
    return "\n".join(lines + [""] + [f"- {n}" for n in t.notes]) + "\n"


def frame(t: Table) -> pd.DataFrame:
    """The table as display strings: index the row labels, columns (dataset, ATE|RTE)."""
    cols = pd.MultiIndex.from_tuples([(c, m.split("_")[0].upper()) for c in t.columns for m in METRICS])
    return pd.DataFrame([[t.text(lab, c, m) for c in t.columns for m in METRICS] for _, lab in t.rows],
                        index=pd.Index([lab for _, lab in t.rows]), columns=cols)


def styled(t: Table, styles: dict[str, str], escape: str, arrows: dict[str, str]):
    """pandas Styler of ``frame(t)``: every cell, row label and header escaped for ``escape``
    ("latex" or "html"), then the arrows swapped in; marked cells get ``styles[mark]``."""
    df = frame(t)
    marks = [[styles.get(t.marks.get((lab, c, m)), "") for c in t.columns for m in METRICS] for _, lab in t.rows]

    def swap(text: str) -> str:
        for k, v in arrows.items():
            text = text.replace(k, v)
        return text
    return (df.style.format(swap, escape=escape).format_index(escape=escape, axis=0)
            .format_index(escape=escape, axis=1).apply(lambda _: pd.DataFrame(marks, index=df.index, columns=df.columns),
                                                       axis=None))


def to_latex(t: Table) -> str:
    """booktabs tabular through pandas' Styler (every special character escaped); a midrule before the ablation block."""
    st = styled(t, {"best": "textbf: --rwrap;", "better": "underline: --rwrap;"}, "latex",
                {"↑": r"$\uparrow$", "↓": r"$\downarrow$"}).map_index(lambda _: "textbf: --rwrap;", axis=1, level=0)
    body = st.to_latex(hrules=True, multicol_align="c", column_format="l" + "cc" * len(t.columns)).splitlines()
    first_ablation = next((i for i, (b, _) in enumerate(t.rows) if b == "ablation"), None)
    if first_ablation is not None:
        mid = body.index(r"\midrule")
        body.insert(mid + 1 + first_ablation, r"\midrule")
    comment = lambda s: "".join(f"% {line}\n" for line in s.splitlines())  # noqa: E731
    return comment(t.title) + "".join(comment(n) for n in t.notes) + "\n".join(body) + "\n"


def to_rows(t: Table, source: str) -> list[dict]:
    """CSV rows: source, block, method, dataset, metric, value, mark."""
    rows = []
    for b, lab in t.rows:
        for c in t.columns:
            for m in METRICS:
                if (lab, c, m) in t.values:
                    mark = t.marks.get((lab, c, m)) or t.marks.get((lab, c, m, "arrow")) or ""
                    lo, hi, n = t.spread.get((lab, c, m), t.spread.get(("CKANIO", c, m), (None, None, 1)))
                    rows.append({"source": source, "block": b, "method": lab, "dataset": c, "metric": m,
                                 "value": round(t.values[(lab, c, m)], 6), "min": lo, "max": hi, "seeds": n,
                                 "mark": mark})
    return rows


def to_html_table(t: Table) -> str:
    """The table through pandas' Styler (escaped), rows of the ablation block shaded; title and notes beside it."""
    st = styled(t, {"best": "font-weight: bold;", "better": "text-decoration: underline;"}, "html", {})
    shade = [["background: #f6f6f6;" if b == "ablation" else "" for _ in range(2 * len(t.columns))] for b, _ in t.rows]
    df = frame(t)
    st = st.apply(lambda _: pd.DataFrame(shade, index=df.index, columns=df.columns), axis=None)
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in t.notes)
    return f"<h2>{html.escape(t.title)}</h2>{st.to_html()}<ul>{notes}</ul>"


def bars_figure(df: pd.DataFrame, title: str):
    """Grouped bars: ATE and RTE per dataset, one colour per method."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=1, cols=2, subplot_titles=("ATE (m)", "RTE (m)"))
    agg = df.groupby(["method", "dataset"], sort=False)[list(METRICS)].agg(["mean", "min", "max"])
    for i, method in enumerate(dict.fromkeys(df["method"])):
        g = agg.loc[method]
        for j, m in enumerate(METRICS):  # bars: the seed mean; whiskers: min..max over seeds
            err = dict(type="data", symmetric=False, array=g[(m, "max")] - g[(m, "mean")],
                       arrayminus=g[(m, "mean")] - g[(m, "min")], visible=bool((g[(m, "max")] > g[(m, "min")]).any()))
            fig.add_trace(go.Bar(x=list(g.index), y=g[(m, "mean")], error_y=err, name=method, legendgroup=method,
                                 showlegend=j == 0, marker_color=f"hsl({(i * 47) % 360},60%,50%)"), row=1, col=j + 1)
    fig.update_layout(title=title, barmode="group", template="plotly_white", height=420,
                      legend=dict(orientation="h", y=-0.2))
    return fig


def matrix_notes(df: pd.DataFrame, cfg: MatrixConfig) -> list[str]:
    tr = cfg.train
    seeds = sorted(set(df["seed"]))
    spread = (df.groupby(["method", "dataset"])["ate_m"].agg(lambda v: v.max() - v.min()).median()
              if len(seeds) > 1 else None)
    nll = sorted(set(df.loc[df["loss"] == "nll", "method"]))
    seq = sorted(set(df.loc[df.get("protocol", pd.Series("window", index=df.index)) == "sequence", "method"]))
    wall = df["wall_seconds"].sum()
    return [CONVENTION,
            f"protocol: every method on the same windows ({cfg.windows.window} samples, stride {cfg.windows.stride}, "
            f"{cfg.windows.target_dim}-D mean velocity), Adam lr {tr.lr:g}, batch {tr.batch_size}, up to {tr.epochs} epochs"
            + (f" x {tr.windows_per_epoch} windows" if tr.windows_per_epoch else "") + ", best on validation; loss MSE"
            + (f" (NLL for {', '.join(nll)})" if nll else "")
            + (f"; RoNIN's sequence protocol (400/100 windows, per-frame loss on cumulative positions) for "
               f"{', '.join(seq)}" if seq else "") + ("" if nll or seq else " for every method (the uniform protocol)"),
            (f"mean of {len(seeds)} training seeds ({', '.join(map(str, seeds))}; same split), median ATE range "
             f"between seeds {spread:.2f} m (min/max per cell in table1.csv)" if spread is not None else
             f"1 seed ({seeds[0]}): no spread measured") + "; test sequences per column: "
            + ", ".join(f"{d} {n}" for d, n in df.groupby("dataset", sort=False)["n_test"].first().items()),
            f"cells: {len(df)}; summed cell wall time {wall / 60:.1f} min", gravity_note(cfg)] + ckanio_versus(df)


def gravity_note(cfg: MatrixConfig) -> str:
    """What the w/o-gravity column is, or why there is none (docs/results.md: under standardised input it means nothing)."""
    cols = [c.name for c in cfg.columns if c.remove_gravity]
    if not cols:
        return ("no w/o-gravity column: left out of the matrix (under standardised input the per-channel mean removes "
                "a constant g, so the ablation would show only seed noise; --gravity-column --input-treatment "
                "as-published runs it)")
    return (f"w/o-gravity column {', '.join(cols)}: input {cfg.train.input_treatment} (g subtracted from world z); "
            "the arrows compare each method with itself on the with-gravity column")


def ckanio_versus(df: pd.DataFrame) -> list[str]:
    """One line: in how many columns CKANIO's (seed-mean) ATE is below each baseline's, and the
    median ratio CKANIO / baseline over the columns."""
    ate = df.groupby(["method", "dataset"], sort=False)["ate_m"].mean().unstack()
    if "CKANIO" not in ate.index:
        return []
    parts = []
    for method in ate.index:
        if method == "CKANIO":
            continue
        both = ate.loc[["CKANIO", method]].dropna(axis=1)
        if both.shape[1]:
            ratio = both.loc["CKANIO"] / both.loc[method]
            parts.append(f"{method} {int((ratio < 1).sum())}/{both.shape[1]} (x{ratio.median():.2f})")
    return ["CKANIO's ATE below the method's in k/n columns (median ATE ratio CKANIO / method): " + "; ".join(parts)]


def write_tables(out_dir: Path, matrix_dirs: Path | list[Path], paper: Path | None = None,
                 show_ci: bool = False, evaluation: str | None = None) -> dict[str, Path]:
    """Render the matrix, or the seed mean of several (and the paper's table), into
    out_dir/table1.{md,csv,tex,html}. Where every cell has per-walk scores (metrics.csv) the marks
    follow the intervals (workbench/reports/table_intervals.py); ``show_ci`` prints mean ± half-width."""
    dirs = [Path(matrix_dirs)] if isinstance(matrix_dirs, (str, Path)) else [Path(d) for d in matrix_dirs]
    df, cfg = collect_many(dirs, evaluation)
    matrix_dir = ", ".join(d.name for d in dirs)
    notes = matrix_notes(df, cfg)
    if evaluation:
        from ckanio.study.comparison import check_backends
        check_backends({Path(f"{d}/{m}"): b for d, m, b in zip(df["dataset"], df["model"], df["backend"])})
        notes.append(f"scores from every cell's evaluations/{evaluation}/ (`workbench eval`; backend "
                     f"{', '.join(sorted(set(df['backend'])))}), not the evaluation training wrote")
    ours = build(df, f"Ours: {matrix_dir}", notes)
    ours.show_ci = show_ci
    scores = per_walk_scores(dirs, evaluation)
    if scores is not None and len(scores) == len(df.groupby(["model", "dataset"])):
        from workbench.reports.table_intervals import apply_intervals
        apply_intervals(ours, df, scores)
    else:
        ours.notes.append("marks without intervals: some cells have no per-walk scores (metrics.csv), so bold and "
                          "arrows compare means only")
    tables = [("ours", ours, df)]
    if paper is not None:
        pdf = paper_frame(paper)
        tables.append(("paper", build(pdf, "Paper (reported, Table 1 of ckanio.tex; not rerun here)",
                                      ["as reported by the paper, RoNIN element-wise convention"]), pdf))
    from ckanio.storage.ownership import claim_dir

    out_dir = claim_dir(Path(out_dir), "table")  # absent, empty or a table folder of ours
    paths = {k: out_dir / f"table1.{k}" for k in ("md", "csv", "tex", "html")}
    from ckanio.storage.atomic import atomic_write_bytes, atomic_write_csv
    atomic_write_bytes(paths["md"], "\n".join(to_markdown(t) for _, t, _ in tables).encode())
    atomic_write_csv(paths["csv"], [r for s, t, _ in tables for r in to_rows(t, s)])
    atomic_write_bytes(paths["tex"], "\n".join(to_latex(t) for _, t, _ in tables).encode())
    parts = []
    for i, (_, t, frame) in enumerate(tables):
        fig = bars_figure(frame, t.title)
        parts.append(to_html_table(t) + fig.to_html(full_html=False, include_plotlyjs=(i == 0)))
    style = ("body{font-family:sans-serif;margin:24px}table{border-collapse:collapse;font-size:13px}"
             "td,th{border:1px solid #ccc;padding:3px 6px;text-align:right}td:first-child{text-align:left}"
             "tr.ablation{background:#f6f6f6}")
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>Table 1</title><style>{style}</style></head>"
            f"<body><h1>Table 1 — {html.escape(str(matrix_dir))}</h1>{''.join(parts)}"
            f"<script type='application/json' id='table-data'>{json.dumps(to_rows(ours, 'ours'))}</script></body></html>")
    atomic_write_bytes(paths["html"], page.encode())
    return paths
