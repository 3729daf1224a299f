"""Timestamp checks and the one repair we make, shared by every reader.

Loggers sometimes write a sample twice (the same timestamp on consecutive rows). A few such
duplicates (at most 1 % of rows) are dropped and the repair is recorded in the sequence's
``meta["repairs"]``, which `workbench data inspect` prints. A timestamp that goes backwards, or
more duplicates than that, is an error: the file is not what its layout promises. Short gaps are
kept as they are (windows spanning them are still 200 samples); inspect reports them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ckanio.utils.errors import DataError

MAX_DUPLICATE_FRACTION = 0.01


def keep_increasing(t: np.ndarray, path: Path | str, row_offset: int = 1) -> tuple[np.ndarray, list[str]]:
    """(boolean mask of rows to keep, repair notes). ``row_offset`` maps index 0 to a file row."""
    d = np.diff(t)
    if (d < 0).any():
        i = int(np.argmax(d < 0)) + 1
        raise DataError(path, f"timestamps are not strictly increasing (row {i + row_offset} goes back in time)")
    dup = d == 0
    n_dup = int(dup.sum())
    if n_dup > max(1, MAX_DUPLICATE_FRACTION * len(t)):
        raise DataError(path, f"timestamps are not strictly increasing: {n_dup} duplicates "
                              f"(more than {100 * MAX_DUPLICATE_FRACTION:g} % of rows, not repaired)")
    keep = np.ones(len(t), dtype=bool)
    keep[1:][dup] = False
    return keep, ([f"dropped {n_dup} sample(s) with a duplicate timestamp"] if n_dup else [])


def check_rate(t_s: np.ndarray, expected_hz: float, path: Path | str, tolerance: float = 0.1) -> float:
    """Median rate in Hz; a DataError when it is off the layout's rate by more than ``tolerance``."""
    if len(t_s) < 2:
        return float("nan")
    rate = float(1.0 / np.median(np.diff(t_s)))
    if abs(rate - expected_hz) > tolerance * expected_hz:
        raise DataError(path, f"sample rate {rate:.1f} Hz is far from this layout's {expected_hz:g} Hz")
    return rate
