"""A walk streamed through ``workbench infer --stream`` with heading fusion, read back (the tests of the holds)."""

from __future__ import annotations

import csv
from pathlib import Path


def streamed_rows(run: Path, seq, tmp_path: Path, hold: str) -> list[dict]:
    """The rows (t, v..., p...) that ``workbench infer RUN --stream`` writes for ``seq`` with ``--heading-fusion
    hold``; asserts the command succeeded."""
    from ckanio.deploy.streaming import write_imu_csv
    from workbench.cli import main
    imu, out = write_imu_csv(seq, tmp_path / f"imu-{hold}.csv"), tmp_path / f"streamed-{hold}.csv"
    assert main(["infer", str(run), "--stream", str(imu), "--heading-fusion", hold, "--out", str(out), "--quiet"]) == 0
    with out.open() as f:
        return list(csv.DictReader(f))
