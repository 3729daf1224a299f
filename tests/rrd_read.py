"""Read a .rrd back with rerun's own chunk reader, for assertions (no extra dependency)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np


def read_rrd(path: Path) -> dict[str, dict[str, list]]:
    """{entity path: {column name: [row values, ...]}}, chunks of one entity concatenated in
    time order (static chunks first). Row values are python lists as pyarrow returns them."""
    import rerun as rr

    chunks = rr.chunk.RrdReader(str(path)).stream().to_chunks()
    by_entity: dict[str, list] = defaultdict(list)
    for c in chunks:
        rb = c.to_record_batch()
        key = None
        if "time" in rb.schema.names:
            key = rb.column("time").cast("int64").to_numpy()[0] if len(rb) else 0
        by_entity[str(c.entity_path)].append((key is not None, key or 0, rb))
    out: dict[str, dict[str, list]] = {}
    for entity, parts in by_entity.items():
        cols: dict[str, list] = defaultdict(list)
        for _, _, rb in sorted(parts, key=lambda p: (p[0], p[1])):
            for name in rb.schema.names:
                if name != "rerun.controls.RowId":
                    cols[name].extend(rb.column(name).to_pylist())
        out[entity] = dict(cols)
    return out


def points(rows: list) -> np.ndarray:
    """Rows of one-point batches -> (N, 3)."""
    return np.array([r[0] for r in rows], dtype=np.float32)


def strips(value: list) -> list[np.ndarray]:
    """A static LineStrips value (list of strips) -> list of (K, 2|3) arrays."""
    return [np.array(s, dtype=np.float32) for s in value]
