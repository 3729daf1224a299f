"""What the project may write into and delete: only folders it created, proven by a marker.

Every folder ckanio creates for its output (a run, a matrix, a synthetic dataset, an export or a
table folder, a dataset being written) gets a small marker file ``.ckanio`` first:

    {"created_by": "ckanio", "kind": "run" | "matrix" | "dataset" | "export" | "table" | "analysis" | "partial"}

The rules, used by every writer:

- ``check_output_dir(path, kind)`` (pure, for the resolve step): a folder may be written into
  when it does not exist, is empty, or carries our marker of the same kind. Anything else — a
  user's folder, a real dataset, a folder of another kind — is one ``OutputError`` naming it.
- ``claim_dir(path, kind)`` creates the folder (or takes the empty one) and writes the marker.
- ``remove_owned(path, kind)`` deletes a folder only when its marker says we made it.

Run and matrix folders made before markers existed are recognised by their own files
(``config.json`` / ``matrix.json``); they are never deleted, only resumed or read.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from ckanio.utils.errors import OutputError

MARKER = ".ckanio"
KINDS = ("run", "matrix", "dataset", "export", "table", "analysis", "realism", "partial", "evaluation")


def marker_kind(path: Path) -> str | None:
    """The kind in ``path/.ckanio``, or None when the folder holds no (readable) marker."""
    try:
        m = json.loads((Path(path) / MARKER).read_text())
    except (OSError, ValueError):
        return None
    return m.get("kind") if isinstance(m, dict) and m.get("created_by") == "ckanio" else None


def is_owned(path: Path, kind: str) -> bool:
    return marker_kind(path) == kind


def check_output_dir(path: Path, kind: str) -> None:
    """Raise unless ``path`` is absent, an empty folder, or ours of this ``kind``. Writes nothing."""
    path = Path(path)
    if not path.exists():
        return
    if not path.is_dir():
        raise OutputError(path, "exists and is not a folder")
    found = marker_kind(path)
    if found == kind:
        return
    if not any(path.iterdir()):
        return
    if found is not None:
        raise OutputError(path, f"is a ckanio {found} folder, not a {kind} folder; choose another output folder")
    raise OutputError(path, f"exists, is not empty and was not created by ckanio (no {MARKER} marker); "
                            "nothing was written: choose another output folder")


def claim_dir(path: Path, kind: str) -> Path:
    """Create ``path`` (parents too) or take the empty/owned one, and write its marker."""
    assert kind in KINDS, kind
    path = Path(path)
    check_output_dir(path, kind)
    path.mkdir(parents=True, exist_ok=True)
    if marker_kind(path) != kind:
        (path / MARKER).write_text(json.dumps({"created_by": "ckanio", "kind": kind}) + "\n")
    return path


def relabel(path: Path, old: str, new: str) -> None:
    """Change the kind of a folder of ours (a finished ``partial`` becomes a ``dataset``)."""
    if not is_owned(path, old):
        raise OutputError(path, f"carries no ckanio {old} marker")
    (Path(path) / MARKER).write_text(json.dumps({"created_by": "ckanio", "kind": new}) + "\n")


def remove_owned(path: Path, kind: str) -> None:
    """Delete a folder ckanio created (its marker says ``kind``); refuse anything else."""
    path = Path(path)
    if not path.exists():
        return
    if not is_owned(path, kind):
        raise OutputError(path, f"would be deleted, but it carries no ckanio {kind} marker; nothing was deleted")
    shutil.rmtree(path)
