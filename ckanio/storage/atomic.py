"""Atomic writes: every file goes to ``<name>.tmp``, is fsynced, then renamed into place, so a
crash leaves the old file or the new one, never half of one."""

from __future__ import annotations

import csv
import io
import json
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator


def tmp_path(path: Path) -> Path:
    return path.with_name(path.name + ".tmp")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = tmp_path(path)
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=False) + "\n").encode())


def atomic_write_csv(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    if rows:
        fields = list(dict.fromkeys(k for r in rows for k in r))  # rows of older runs may lack newer columns
        writer = csv.DictWriter(buf, fieldnames=fields, restval="")
        writer.writeheader()
        writer.writerows(rows)
    atomic_write_bytes(path, buf.getvalue().encode())


def atomic_torch_save(path: Path, obj: Any) -> None:
    """torch.save to ``<name>.tmp``, fsync, rename: a crash leaves the old checkpoint or the new one."""
    tmp = tmp_path(path)
    import torch

    with open(tmp, "wb") as f:
        torch.save(obj, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


@contextmanager
def atomic_h5(path: Path) -> Iterator[Any]:
    """``with atomic_h5(path) as f:`` an h5py.File open for writing at ``<name>.tmp``, fsynced and
    renamed onto ``path`` when the block ends without an error (the temporary file is removed otherwise)."""
    import h5py

    path = Path(path)
    tmp = tmp_path(path)
    try:
        with h5py.File(tmp, "w") as f:
            yield f
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()  # our own temporary file: a failed write leaves nothing behind


@contextmanager
def atomic_text(path: Path) -> Iterator[Any]:
    """``with atomic_text(path) as f:`` a text file written line by line at ``<name>.tmp`` (nothing held in
    memory), fsynced and renamed onto ``path`` when the block ends without an error, removed otherwise."""
    path = Path(path)
    tmp = tmp_path(path)
    try:
        with open(tmp, "w") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()  # our own temporary file
