"""Table 1 from a small hand-made matrix: layout, best per column, gravity arrows, the ablation
block, the four output formats, and the paper's numbers beside ours."""

import csv
import json
from pathlib import Path

import pytest
from conftest import SHARED

from ckanio.study.matrix import Column, MatrixConfig, cell_dir
from ckanio.utils.errors import RunError
from workbench.reports.table1 import (
    build,
    collect,
    paper_frame,
    to_latex,
    to_markdown,
    write_tables,
)

# (column, method) -> (ATE, RTE)
VALUES = {("A", "ronin-resnet"): (5.0, 3.0), ("A", "tlio"): (4.0, 3.5), ("A", "ckanio"): (3.0, 3.2),
          ("A", "ckanio-noeksa"): (3.5, 3.1),
          ("B", "ronin-resnet"): (2.0, 2.5), ("B", "tlio"): (2.5, 2.4), ("B", "ckanio"): (2.2, 2.6),
          ("B", "ckanio-noeksa"): (2.4, 2.7),
          ("B (w/o gravity)", "ronin-resnet"): (1.5, 2.6), ("B (w/o gravity)", "tlio"): (2.6, 2.0),
          ("B (w/o gravity)", "ckanio"): (1.9, 2.6)}


@pytest.fixture
def matrix(tmp_path) -> Path:
    cols = [Column("A", "ronin:/a"), Column("B", "ronin:/b"), Column("B (w/o gravity)", "ronin:/b", True, "B")]
    cfg = MatrixConfig(cols, methods=["ronin-resnet", "tlio", "ckanio", "ckanio-noeksa"])
    (tmp_path / "matrix.json").write_text(json.dumps(cfg.to_dict()))
    for (col, method), (ate, rte) in VALUES.items():
        d = cell_dir(tmp_path, next(c for c in cols if c.name == col), method)
        d.mkdir(parents=True)
        (d / "config.json").write_text(json.dumps({"train": {"loss": "mse", "protocol": "window"}, "seed": 0}))
        (d / "metrics.json").write_text(json.dumps({"mean": {"ate_m": ate, "rte_m": rte, "pde": 0.05},
                                                    "n_sequences": 2, "wall_seconds": 10.0}))
    return tmp_path


def test_layout_best_arrows_and_ablation(matrix):
    df, cfg = collect(matrix)
    t = build(df, "ours")
    assert t.columns == ["A", "B", "B (w/o gravity)"]
    assert [lab for _, lab in t.rows] == ["RoNIN ResNet", "TLIO", "CKANIO", "CKANIO (w/o EKSA)", "Full CKANIO"]
    assert t.marks[("CKANIO", "A", "ate_m")] == "best" and t.marks[("RoNIN ResNet", "A", "rte_m")] == "best"
    assert t.marks[("RoNIN ResNet", "B", "ate_m")] == "best" and t.marks[("TLIO", "B", "rte_m")] == "best"
    assert t.marks[("RoNIN ResNet", "B (w/o gravity)", "ate_m")] == "best"
    # arrows: w/o gravity vs the same method with gravity
    assert t.text("RoNIN ResNet", "B (w/o gravity)", "ate_m") == "1.500↓"
    assert t.text("TLIO", "B (w/o gravity)", "ate_m") == "2.600↑"
    assert t.text("CKANIO", "B (w/o gravity)", "rte_m") == "2.600"   # equal: no arrow
    # ablation block: the better of w/o EKSA and Full CKANIO underlined, no w/o-gravity entries
    assert t.marks[("Full CKANIO", "A", "ate_m")] == "better" and t.marks[("CKANIO (w/o EKSA)", "A", "rte_m")] == "better"
    assert t.text("CKANIO (w/o EKSA)", "B (w/o gravity)", "ate_m") == "-"
    md = to_markdown(t)
    assert "| CKANIO | **3.000** | 3.200 |" in md and "<u>3.000</u>" in md and "| *ablation* |" in md
    tex = to_latex(t)
    assert r"\textbf{3.000}" in tex and r"\underline{3.100}" in tex and r"\multicolumn{2}{c}{\textbf{B (w/o gravity)}}" in tex


def test_write_tables_all_formats_with_the_paper(matrix, tmp_path):
    paper = tmp_path / "paper.csv"
    paper.write_text("method,dataset,ate_m,rte_m,block\nCKANIO,RoNIN,3.814,3.272,comparison\n"
                     "TLIO,RoNIN,6.481,3.746,comparison\nCKANIO,TLIO,1.420,3.509,comparison\n"
                     "CKANIO,TLIO (w/o gravity),1.322,1.118,gravity\n")
    paths = write_tables(tmp_path / "out", matrix, paper)
    md = paths["md"].read_text()
    assert "Ours:" in md and "Paper (reported" in md and "RoNIN element-wise" in md
    assert "RoNIN ResNet 1/3 (x1.10)" in md  # CKANIO 3.0/5.0, 2.2/2.0, 1.9/1.5
    assert "1.322↓" in md  # the paper's w/o-gravity column is compared with its TLIO column
    rows = list(csv.DictReader(paths["csv"].open()))
    assert {r["source"] for r in rows} == {"ours", "paper"}
    assert any(r["source"] == "ours" and r["method"] == "CKANIO" and r["dataset"] == "A" and r["mark"] == "best"
               for r in rows)
    page = paths["html"].read_text()
    assert "<table" in page and "plotly" in page.lower() and page.count("<h2>") == 2
    assert r"\begin{tabular}" in paths["tex"].read_text()


@pytest.mark.skipif(not (SHARED / "paper" / "table1.csv").is_file(), reason="../shared is absent")
def test_the_papers_own_table_marks_ckanio_best_on_ronin():
    t = build(paper_frame(SHARED / "paper" / "table1.csv"), "paper")
    assert t.columns[-1] == "TLIO (w/o gravity)" and t.marks[("CKANIO", "RoNIN", "ate_m")] == "best"
    assert t.text("RoNIN TCN", "TLIO (w/o gravity)", "ate_m") == "3.939↑"  # as printed in the paper
    assert t.marks[("IMUNet", "TLIO", "rte_m")] == "best"


def test_table_cli_and_missing_matrix(matrix, tmp_path):
    from workbench.cli import main
    assert main(["table", str(matrix)]) == 0
    assert (matrix / "table" / "table1.html").is_file()
    assert main(["table", str(tmp_path / "nothing")]) == 2


def test_seeds_are_averaged_with_their_range(matrix, tmp_path):
    import shutil
    other = tmp_path / "seed1"
    shutil.copytree(matrix, other)
    for p in other.glob("*/*/metrics.json"):
        s = json.loads(p.read_text())
        s["mean"]["ate_m"] += 1.0
        p.write_text(json.dumps(s))
    for p in other.glob("*/*/config.json"):
        p.write_text(json.dumps({"train": {"loss": "mse", "protocol": "window"}, "seed": 1}))
    paths = write_tables(tmp_path / "out", [matrix, other])
    md = paths["md"].read_text()
    assert "| CKANIO | **3.500** | 3.200 |" in md and "mean of 2 training seeds" in md
    row = next(r for r in csv.DictReader(paths["csv"].open()) if r["method"] == "CKANIO" and r["dataset"] == "A"
               and r["metric"] == "ate_m")
    assert (float(row["min"]), float(row["max"]), row["seeds"]) == (3.0, 4.0, "2")
    # matrices of other settings are not averaged
    (other / "matrix.json").write_text((other / "matrix.json").read_text().replace('"A"', '"Z"'))
    with pytest.raises(Exception, match="only matrices that differ in --seed"):
        write_tables(tmp_path / "out2", [matrix, other])


def _unescaped(text: str, ch: str) -> int:
    """Occurrences of ``ch`` not preceded by a backslash."""
    import re
    return len(re.findall(r"(?<!\\)" + re.escape(ch), text))


def test_special_characters_render_in_every_format():
    import html as html_lib

    import pandas as pd

    from workbench.reports.table1 import to_html_table
    col, meth = "50% walks & more_", "Net #1 {x}~^"
    df = pd.DataFrame([{"method": meth, "dataset": col, "base": None, "ate_m": 1.0, "rte_m": 2.0, "block": "comparison"},
                       {"method": "B", "dataset": col, "base": None, "ate_m": 3.0, "rte_m": 1.0, "block": "comparison"}])
    t = build(df, "title with 100% & _", ["note: 5% & #"])
    assert col in to_markdown(t) and meth in to_markdown(t)
    tex = to_latex(t)
    body = "\n".join(line for line in tex.splitlines() if not line.startswith("%"))  # comments may hold anything
    assert r"50\% walks \& more\_" in body and r"Net \#1 \{x\}" in body
    for ch in "%#_$":
        assert _unescaped(body, ch) == 0, (ch, body)
    opened = _unescaped(body, "{")
    assert opened == _unescaped(body, "}") and opened > 0  # braces balance
    rows = [line for line in body.splitlines() if line.endswith(r"\\")]
    assert all(_unescaped(r, "&") == 2 for r in rows if "multicolumn" not in r), rows  # 3 columns: 2 separators
    page = to_html_table(t)
    assert html_lib.escape(col) in page and html_lib.escape(meth) in page and "& more" not in page.replace("&amp; more", "")


def _cell(d: Path, model: str, seed: int, values: dict, data: str) -> None:
    d.mkdir(parents=True)
    (d / "config.json").write_text(json.dumps({"model": {"name": model, "args": {}}, "seed": seed,
                                               "data": {"spec": data, "split_seed": 0},
                                               "train": {"loss": "mse", "protocol": "window"}}))
    with open(d / "metrics.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["sequence", "ate_m", "rte_m", "pde", "ate_euclid_m", "rte_euclid_m"])
        for name, v in values.items():
            w.writerow([name, v, v, 0.05, v, v])
    mean = sum(values.values()) / len(values)
    (d / "metrics.json").write_text(json.dumps({"mean": {"ate_m": mean, "rte_m": mean, "pde": 0.05},
                                                "n_sequences": len(values), "wall_seconds": 1.0}))


def test_marks_follow_the_intervals(tmp_path):
    """A: ckanio clearly best (x0.5) -> bold; B: within 1 % -> (tie); w/o gravity: x1.5 -> up, x1.0 -> equal sign."""
    import numpy as np
    rng = np.random.default_rng(0)
    walks = [f"w{i:02d}" for i in range(12)]
    cols = [Column("A", "ronin:/a"), Column("B", "ronin:/b"), Column("B (w/o gravity)", "ronin:/b", True, "B")]
    dirs = []
    for seed in range(3):
        d = tmp_path / f"m{seed}"
        d.mkdir()
        (d / "matrix.json").write_text(json.dumps(MatrixConfig(cols, methods=["ronin-resnet", "ckanio"]).to_dict()))
        base = {c.name: {w: float(rng.lognormal()) + 1 for w in walks} for c in cols[:2]}
        noise = lambda: float(np.exp(rng.normal(0, 0.01)))  # noqa: E731
        _cell(cell_dir(d, cols[0], "ronin-resnet"), "ronin-resnet", seed, base["A"], "ronin:/a")
        _cell(cell_dir(d, cols[0], "ckanio"), "ckanio", seed, {w: 0.5 * v * noise() for w, v in base["A"].items()}, "ronin:/a")
        _cell(cell_dir(d, cols[1], "ronin-resnet"), "ronin-resnet", seed, base["B"], "ronin:/b")
        _cell(cell_dir(d, cols[1], "ckanio"), "ckanio", seed, {w: v * noise() for w, v in base["B"].items()}, "ronin:/b")
        _cell(cell_dir(d, cols[2], "ronin-resnet"), "ronin-resnet", seed, {w: 1.5 * v for w, v in base["B"].items()},
              "ronin:/b")
        _cell(cell_dir(d, cols[2], "ckanio"), "ckanio", seed, {w: v * noise() for w, v in base["B"].items()}, "ronin:/b")
        dirs.append(d)
    paths = write_tables(tmp_path / "out", dirs, show_ci=True)
    md = paths["md"].read_text()
    rows = {line.split("|")[1].strip(): line for line in md.splitlines() if line.startswith("| ")}
    assert "**" in rows["CKANIO"].split("|")[2]                     # A ATE: bold, separable
    b_cells = [rows["CKANIO"].split("|")[4], rows["RoNIN ResNet"].split("|")[4]]
    assert any("(tie)" in c for c in b_cells) and not any("**" in c for c in b_cells)
    assert "↑" in rows["RoNIN ResNet"].split("|")[6] and "≈" in rows["CKANIO"].split("|")[6]
    assert " ± " in rows["CKANIO"].split("|")[2]
    assert "paired 95 % interval" in md and "3 seed(s), 12 test walks per column" in md


def test_matrices_of_other_settings_are_not_averaged_as_seeds(tmp_path):
    """Two matrices that differ in the learning rate are two methods, not seeds of one (ckanio/study/identity.py)."""
    cols = [Column("A", "ronin:/a")]
    dirs = []
    for seed, lr in ((0, 1e-3), (1, 3e-4)):
        d = tmp_path / f"m{seed}"
        d.mkdir()
        cfg = MatrixConfig(cols, methods=["ckanio"])
        cfg.train.lr, cfg.train.seed = lr, seed
        (d / "matrix.json").write_text(json.dumps(cfg.to_dict()))
        _cell(cell_dir(d, cols[0], "ckanio"), "ckanio", seed, {"w0": 1.0, "w1": 2.0}, "ronin:/a")
        dirs.append(d)
    with pytest.raises(RunError, match="differs from .* in lr, not only in the seed"):
        write_tables(tmp_path / "out", dirs)
    cfg = json.loads((dirs[1] / "matrix.json").read_text())
    cfg["train"]["lr"] = 1e-3
    (dirs[1] / "matrix.json").write_text(json.dumps(cfg))  # only the seed differs now
    assert write_tables(tmp_path / "out2", dirs)["md"].is_file()


def test_the_gravity_column_is_left_out_by_default_and_table1_says_which(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    from ckanio.config.train import TrainConfig
    from ckanio.study.matrix import Column, MatrixConfig
    from workbench.reports.table1 import gravity_note
    root = Path(__file__).resolve().parents[1]

    def reproduce(*args):
        return subprocess.run([sys.executable, "-m", "workbench", "reproduce", str(tmp_path / "m"), *args],
                              capture_output=True, text=True, cwd=root, timeout=120)
    r = reproduce("--gravity-column")
    assert r.returncode == 2 and "measures only seed noise" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "m").exists()
    plain = MatrixConfig(columns=[Column("B", "ronin:/b")])
    assert gravity_note(plain).startswith("no w/o-gravity column: left out of the matrix")
    raw = MatrixConfig(columns=[Column("B", "ronin:/b"), Column("B (w/o gravity)", "ronin:/b", True, "B")],
                       train=TrainConfig(input_treatment="as-published"))
    assert gravity_note(raw).startswith("w/o-gravity column B (w/o gravity): input as-published")


def test_table_of_a_named_evaluation(matrix, capsys):
    """--evaluation NAME tabulates every cell's RUN/evaluations/NAME/ (planted: ten times the ATE); a finished cell
    without it, or int8 beside exact backends, is refused with one line (exit 2) and nothing is written."""
    from workbench.cli import main
    name = "onnxruntime__test-split"
    cols = MatrixConfig.from_dict(json.loads((matrix / "matrix.json").read_text())).columns

    def plant(backend_of=lambda col, method: "onnxruntime"):
        for (col, method), (ate, rte) in VALUES.items():
            d = cell_dir(matrix, next(c for c in cols if c.name == col), method) / "evaluations" / name
            d.mkdir(parents=True, exist_ok=True)
            (d / "metrics.json").write_text(json.dumps({"mean": {"ate_m": 10 * ate, "rte_m": rte, "pde": 0.05},
                                                        "n_sequences": 2, "backend": backend_of(col, method)}))
            (d / "metrics.csv").write_text("sequence,ate_m,rte_m,pde\nw1,1,1,0.1\n")

    with pytest.raises(RunError, match=f"has no evaluation '{name}'"):
        collect(matrix, name)
    plant()
    df, _ = collect(matrix, name)
    got = {(r.dataset, r.model): r.ate_m for r in df.itertuples()}
    assert got == {k: 10 * v[0] for k, v in VALUES.items()}
    assert {(r.dataset, r.model): r.ate_m for r in collect(matrix)[0].itertuples()} == {k: v[0] for k, v in VALUES.items()}
    assert main(["table", str(matrix), "--evaluation", name]) == 0
    md = (matrix / f"table__{name}" / "table1.md").read_text()
    assert "| CKANIO | **30.000** |" in md and f"evaluations/{name}/" in md and not (matrix / "table").exists()
    plant(lambda col, method: "onnxruntime-int8" if method == "tlio" else "onnxruntime")
    capsys.readouterr()
    assert main(["table", str(matrix), "--evaluation", name, "--out", str(matrix / "t2")]) == 2
    assert "refusing to mix backends" in capsys.readouterr().err and not (matrix / "t2").exists()
