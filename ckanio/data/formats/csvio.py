"""Numeric CSV reading with errors that name the file and the problem (shared by the readers).

Headers are matched by name after stripping a leading '#', spaces and a trailing unit in square
brackets, so ``#timestamp [ns]`` and ``w_RS_S_x [rad s^-1]`` are found as ``timestamp`` and
``w_RS_S_x``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ckanio.utils.errors import DataError


def clean_name(name: str) -> str:
    return re.sub(r"\s*\[.*?\]\s*$", "", name.strip().lstrip("#").strip())


def read_numeric_csv(path: Path, required: list[str], header_rows: int = 1,
                     int_columns: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Columns ``required`` of a comma-separated numeric file, as float64 arrays; ``int_columns``
    as exact int64 (nanosecond timestamps do not fit float64's 53-bit mantissa)."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "file does not exist")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise DataError(path, f"cannot read text ({e.__class__.__name__})") from None
    lines = [line for line in text.splitlines() if line.strip()]
    if len(lines) <= header_rows:
        raise DataError(path, "empty file (no data rows)")
    names = [clean_name(n) for n in lines[header_rows - 1].split(",")]
    missing = [c for c in required if c not in names]
    if missing:
        raise DataError(path, f"missing column(s) {', '.join(repr(m) for m in missing)}")
    rows = [line.split(",") for line in lines[header_rows:]]
    short = next((i for i, r in enumerate(rows) if len(r) != len(names)), None)
    if short is not None:
        raise DataError(path, f"row {short + header_rows + 1} has {len(rows[short])} fields, expected {len(names)} "
                              f"(truncated file?)")
    try:
        data = np.array(rows, dtype=np.float64)
        exact = {c: np.array([int(r[names.index(c)]) for r in rows], dtype=np.int64) for c in int_columns}
    except ValueError as e:
        raise DataError(path, f"non-numeric value ({e})") from None
    return {c: exact[c] if c in exact else data[:, names.index(c)] for c in required}
