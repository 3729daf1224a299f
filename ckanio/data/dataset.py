"""A dataset is a root folder of sequence folders, named by a spec ``KIND:PATH``.

Kinds: ``ronin``, ``ridi``, ``imunet``, ``tlio``, ``rnin``, ``euroc`` (one module each under
ckanio/data/formats/) and ``synthetic`` (the embedded generator's output, the RoNIN layout plus
``synthetic.json``, written by the explicit step ``workbench data synth``). A bare PATH is
detected by its layout (RIDI-style folders are read as ``ridi``; name ``imunet:`` to label them
IMUNet). Loading only reads: nothing here writes, generates or deletes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ckanio.data.formats.canonical import is_canonical_sequence, read_canonical
from ckanio.data.formats.euroc import is_euroc_sequence, read_euroc
from ckanio.data.formats.foot import is_foot_sequence, read_foot_walk
from ckanio.data.formats.ridi import is_ridi_sequence, read_imunet, read_ridi
from ckanio.data.formats.rnin import is_rnin_sequence, read_rnin
from ckanio.data.formats.ronin import is_ronin_sequence, read_ronin
from ckanio.data.formats.tlio import is_tlio_sequence, read_tlio
from ckanio.data.sequence import ImuSequence
from ckanio.data.synthetic.generate import MANIFEST
from ckanio.errors import DataError

READERS: dict[str, tuple[Callable[[Path], bool], Callable[[Path], ImuSequence]]] = {
    "ronin": (is_ronin_sequence, read_ronin),
    "euroc": (is_euroc_sequence, read_euroc),
    "ridi": (is_ridi_sequence, read_ridi),
    "imunet": (is_ridi_sequence, read_imunet),
    "tlio": (is_tlio_sequence, read_tlio),
    "rnin": (is_rnin_sequence, read_rnin),
    "ckanio": (is_canonical_sequence, read_canonical),
    "foot": (is_foot_sequence, read_foot_walk),
}


@dataclass
class DataSpec:
    kind: str
    """Reader name ("ronin", "synthetic") or "auto"."""
    path: str
    """Dataset root folder."""

    @staticmethod
    def parse(text: str) -> "DataSpec":
        kind, sep, path = text.partition(":")
        if not sep:
            return DataSpec("auto", text)
        if kind not in READERS and kind not in ("synthetic", "auto"):
            raise DataError(text, f"unknown dataset kind '{kind}'; known: {', '.join(sorted([*READERS, 'synthetic']))}")
        return DataSpec(kind, path)

    def __str__(self) -> str:
        return f"{self.kind}:{self.path}"


def sequence_folders(root: Path, kind: str) -> tuple[str, list[Path]]:
    """The sequence folders under ``root`` and the reader kind they match."""
    if not root.is_dir():
        raise DataError(root, "dataset folder does not exist")
    subdirs = sorted(p for p in root.iterdir() if p.is_dir())
    kinds = [kind] if kind != "auto" else list(READERS)
    for k in kinds:
        detect = READERS[k][0]
        found = [p for p in subdirs if detect(p)] or ([root] if detect(root) else [])
        if found:
            return k, found
    wanted = " or ".join(kinds)
    raise DataError(root, f"no sequence folders in the {wanted} layout found (looked in {len(subdirs)} sub-folders)")


SPLIT_FILE = "split.json"
"""A dataset root may fix its test walks: {"test": [names]} (e.g. RoNIN's unseen subjects, the
synthetic benchmark's unseen column). Then the split seed divides only the others."""


def fixed_test_split(root: str | Path) -> list[str] | None:
    """The test walks named by ``root/split.json``, or None when the dataset has no such file."""
    path = Path(root) / SPLIT_FILE
    if not path.is_file():
        return None
    try:
        test = json.loads(path.read_text())["test"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise DataError(path, f"unreadable split file ({e.__class__.__name__}); it must be {{\"test\": [names]}}") from None
    if not isinstance(test, list) or not all(isinstance(t, str) for t in test):
        raise DataError(path, "'test' must be a list of sequence names")
    return test


def require_synthetic(root: Path) -> None:
    """A ``synthetic:`` dataset must be one the generator wrote (its manifest proves it)."""
    if not root.is_dir():
        raise DataError(root, f"dataset folder does not exist; generate it first with "
                              f"`workbench data synth --out {root}`")
    if not (root / MANIFEST).is_file():
        raise DataError(root, f"no {MANIFEST}: not a synthetic dataset written by `workbench data synth` "
                              "(for a dataset in a public layout name its kind, e.g. ronin:PATH)")


def load_dataset(spec: DataSpec | str, names: list[str] | None = None,
                 progress: Callable[[int, int], None] | None = None) -> list[ImuSequence]:
    """Read every sequence (or only ``names``) of a dataset, sorted by name."""
    spec = DataSpec.parse(spec) if isinstance(spec, str) else spec
    root = Path(spec.path)
    kind = "ronin" if spec.kind == "synthetic" else spec.kind
    if spec.kind == "synthetic":
        require_synthetic(root)
    kind, folders = sequence_folders(root, kind)
    if names is not None:
        by_name = {p.name: p for p in folders}
        missing = [n for n in names if n not in by_name]
        if missing:
            raise DataError(root, f"sequences not found: {', '.join(missing[:5])}")
        folders = [by_name[n] for n in names]
    reader = READERS[kind][1]
    out = []
    for i, folder in enumerate(folders):
        out.append(reader(folder))
        if progress:
            progress(i + 1, len(folders))
    return out
