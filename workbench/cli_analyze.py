"""``workbench analyze RUN [RUN ...]``: why the runs drift (ckanio/analysis.py), as report.html and
summary.md in a new folder (default: RUN/analysis for one run or one matrix column folder, else
the first run's parent folder/analysis)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path


def cmd_analyze(args: argparse.Namespace) -> int:
    from ckanio.analysis import analyze, runs_of
    from ckanio.ownership import check_output_dir, claim_dir
    from workbench.drift_report import write_report

    t0 = time.monotonic()
    runs = runs_of(args.runs)
    out = args.out or (args.runs[0] / "analysis" if len(args.runs) == 1 else args.runs[0].parent / "analysis")
    check_output_dir(out, "analysis")  # before any work: a user's folder is never written into
    a = analyze(runs)
    claim_dir(out, "analysis")
    paths = write_report(a, out)
    print(paths["md"].read_text())
    print(f"wrote {paths['html']} and {paths['md']} ({time.monotonic() - t0:.1f} s)")
    return 0


def add_analyze_command(sub) -> None:
    p = sub.add_parser("analyze", help="why runs drift: heading vs scale, error by motion context, worst segments",
                       description="One HTML report (plotly) and a Markdown summary comparing runs scored on the same "
                                   "test walks: velocity-error CDF, error by speed / turn rate / placement / segment, "
                                   "the heading-vs-scale split per walk, false motion while standing, the worst "
                                   "segments.")
    p.add_argument("runs", type=Path, nargs="+", help="run folders, or a matrix column folder (DIR/<column>)")
    p.add_argument("--out", type=Path, help="output folder (default: RUN/analysis, or <parent>/analysis for several)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_analyze)
