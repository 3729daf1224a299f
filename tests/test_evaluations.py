"""`workbench eval`'s folders (RUN/evaluations/<backend>__<data>/) are what analyze, the viewer and table read when
told (--evaluation NAME), and never otherwise: planted scores in an evaluation show up only where it is asked for."""

from __future__ import annotations

import csv
import hashlib
import json
import shutil
from pathlib import Path

import pytest

from ckanio.engine.execute import evaluate_run
from ckanio.utils.errors import RunError, UsageError
from workbench.cli import main

NAME = "torch__test-split"


def _plant(run: Path, factor: float, backend: str | None = None) -> dict[str, float]:
    """Scale the ATE of every walk in the run's evaluation NAME; returns the planted walk -> ATE."""
    ev = run / "evaluations" / NAME
    rows = list(csv.DictReader((ev / "metrics.csv").open()))
    for r in rows:
        r["ate_m"] = str(float(r["ate_m"]) * factor)
    with (ev / "metrics.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    if backend:
        summary = json.loads((ev / "metrics.json").read_text())
        (ev / "metrics.json").write_text(json.dumps({**summary, "backend": backend}))
    return {r["sequence"]: float(r["ate_m"]) for r in rows}


def _digest(run: Path) -> dict[str, str]:
    """Every file training wrote (not the evaluations' and analyses' folders)."""
    files = [p for p in sorted(run.rglob("*")) if p.is_file()]
    return {str(p.relative_to(run)): hashlib.sha256(p.read_bytes()).hexdigest() for p in files
            if not p.relative_to(run).parts[0].startswith(("evaluations", "analysis"))}


@pytest.fixture
def evaluated(tiny_run, tmp_path) -> Path:
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run, ignore=shutil.ignore_patterns("evaluations", "analysis*"))
    evaluate_run(run, quiet=True, backend="torch")
    return run


def test_analyze_reads_the_named_evaluation_and_only_then(evaluated, tmp_path, capsys):
    from ckanio.explain.analysis import analyze
    own = analyze([evaluated]).walks.set_index("walk")["ate_m"].to_dict()
    planted = _plant(evaluated, 10.0)
    a = analyze([evaluated], evaluation=NAME)
    assert a.walks.set_index("walk")["ate_m"].to_dict() == pytest.approx(planted)
    assert planted == pytest.approx({k: 10 * v for k, v in own.items()})
    assert any(f"evaluations/{NAME}/" in n for n in a.notes)
    assert analyze([evaluated]).walks.set_index("walk")["ate_m"].to_dict() == pytest.approx(own)  # default: training's
    before = _digest(evaluated)
    assert main(["analyze", str(evaluated), "--evaluation", NAME, "--quiet"]) == 0
    assert f"evaluations/{NAME}/" in (evaluated / f"analysis__{NAME}" / "summary.md").read_text()
    assert _digest(evaluated) == before                                                # training's files untouched
    capsys.readouterr()
    assert main(["analyze", str(evaluated), "--evaluation", "onnxruntime__test-split", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "has no evaluation 'onnxruntime__test-split' (it has: torch__test-split" in err and not (tmp_path / "x").exists()


def test_analyze_and_the_viewer_refuse_int8_beside_exact(evaluated, tmp_path):
    from ckanio.explain.analysis import analyze
    from workbench.viewer.data import ViewerData
    other = tmp_path / "other"
    shutil.copytree(evaluated, other)
    _plant(other, 1.0, backend="onnxruntime-int8")
    with pytest.raises(UsageError, match="refusing to mix backends"):
        analyze([evaluated, other], evaluation=NAME)
    with pytest.raises(UsageError, match="refusing to mix backends"):
        ViewerData([evaluated, other], evaluation=NAME)


def test_the_viewer_shows_the_named_evaluation(evaluated, capsys):
    from workbench.run_view import RunView
    from workbench.viewer.data import ViewerData
    own = {k: m["ate_m"] for k, m in RunView.load(evaluated).metrics.items()}
    planted = _plant(evaluated, 3.0)
    view = RunView.load(evaluated, evaluation=NAME)
    assert {k: m["ate_m"] for k, m in view.metrics.items()} == pytest.approx(planted) and view.evaluation == NAME
    assert {k: m["ate_m"] for k, m in RunView.load(evaluated).metrics.items()} == pytest.approx(own)
    data = ViewerData([evaluated], evaluation=NAME)
    mean = data.split_means()[data.labels[0]]["ate_m"]
    assert mean == pytest.approx(sum(planted.values()) / len(planted))
    with pytest.raises(RunError, match="has no evaluation 'nope'"):
        ViewerData([evaluated], evaluation="nope")
    assert main(["view", str(evaluated), "--evaluation", NAME, "--rerun"]) == 2
    assert "--evaluation is shown by the browser workbench" in capsys.readouterr().err
