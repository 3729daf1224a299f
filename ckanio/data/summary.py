"""What `workbench data inspect` reports per sequence (a dataset summary): format, rate,
duration, samples, gaps, path length and speed range, and any repair; a sequence that fails to
load reports its error instead."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ckanio.data.dataset import (
    READERS,
    DataSpec,
    sequence_folders,
    sequence_name,
    skipped_folders,
)
from ckanio.data.sequence import ImuSequence
from ckanio.utils.errors import DataError


def describe(seq: ImuSequence) -> dict:
    dt = np.diff(seq.t)
    med = float(np.median(dt))
    gaps = dt > 1.5 * med
    window = max(int(round(1.0 / med)), 1)  # speed over 1 s
    speed = np.linalg.norm(seq.p_world[window:, :2] - seq.p_world[:-window, :2], axis=1) / (seq.t[window:] - seq.t[:-window])
    return {"sequence": seq.name, "format": seq.meta.get("format", ""), "rate_hz": 1.0 / med,
            "duration_s": seq.duration_s, "samples": seq.n, "gaps": int(gaps.sum()),
            "max_gap_s": float(dt.max()) if len(dt) else 0.0,
            "path_m": float(np.sum(np.linalg.norm(np.diff(seq.p_world[:, :2], axis=0), axis=1))),
            "speed_min_m_s": float(speed.min()) if len(speed) else float("nan"),
            "speed_max_m_s": float(speed.max()) if len(speed) else float("nan"),
            "status": "ok" + "".join(f"; repaired: {r}" for r in seq.meta.get("repairs", []))}


def inspect_dataset(spec: DataSpec | str) -> list[dict]:
    spec = DataSpec.parse(spec) if isinstance(spec, str) else spec
    kind = "ronin" if spec.kind == "synthetic" else spec.kind
    kind, folders = sequence_folders(Path(spec.path), kind, quiet=True)
    rows = []
    for folder in folders:
        try:
            reader = READERS[kind]
            rows.append(describe(reader.read(folder, Path(spec.path)) if reader.find else reader.read(folder)))
        except DataError as e:
            rows.append({"sequence": sequence_name(kind, folder, Path(spec.path)), "format": kind, "status": f"error: {e}"})
    for folder in skipped_folders(Path(spec.path), kind, folders):
        rows.append({"sequence": folder.name, "format": "-", "status": f"skipped: not a {kind} sequence "
                                                                   f"(needs {READERS[kind].needs})"})
    return rows
