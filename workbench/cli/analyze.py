"""``workbench analyze RUN [RUN ...]``: why the runs drift (ckanio/explain/analysis.py), as report.html
and summary.md in a new folder."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, ClassVar

import tyro


@dataclass
class AnalyzeArgs:
    """One HTML report (plotly) and a Markdown summary comparing runs scored on the same test walks:
    velocity-error CDF, error by speed / turn rate / placement / segment, the heading-vs-scale split per walk,
    false motion while standing, the worst segments."""
    at_least_one: ClassVar[str] = "runs"
    runs: tyro.conf.Positional[Annotated[tuple[Path, ...], tyro.conf.arg(metavar="RUN [RUN ...]")]]
    """Run folders, or a matrix column folder (DIR/<column>)."""
    out: Path | None = None
    """Output folder (default: RUN/analysis, or <parent>/analysis for several)."""
    evaluation: str | None = None
    """Analyse every run's RUN/evaluations/NAME/ (`workbench eval`, e.g. onnxruntime__test-split) instead of the
    evaluation training wrote (default output then RUN/analysis__NAME)."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        from ckanio.explain.analysis import analyze, runs_of
        from ckanio.storage.ownership import check_output_dir, claim_dir
        from workbench.reports.drift_report import write_report

        t0 = time.monotonic()
        runs = runs_of(list(self.runs))
        name = f"analysis__{self.evaluation}" if self.evaluation else "analysis"
        out = self.out or (self.runs[0] / name if len(self.runs) == 1 else self.runs[0].parent / name)
        check_output_dir(out, "analysis")  # before any work: a user's folder is never written into
        a = analyze(runs, evaluation=self.evaluation)
        claim_dir(out, "analysis")
        paths = write_report(a, out)
        print(paths["md"].read_text())
        print(f"wrote {paths['html']} and {paths['md']} ({time.monotonic() - t0:.1f} s)")
        return 0
