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
from typing import Callable, NamedTuple

from ckanio.data.formats import canonical, euroc, foot, oxiod, ridi, rnin, ronin, tlio
from ckanio.data.resample import to_rate
from ckanio.data.sequence import ImuSequence
from ckanio.data.synthetic.generate import MANIFEST
from ckanio.utils.errors import DataError, warn


class Reader(NamedTuple):
    detect: Callable[[Path], bool]
    """Whether a folder is one sequence in this layout."""
    read: Callable[[Path], ImuSequence]
    needs: str
    """What a sequence folder of this layout holds (said when a folder is skipped)."""
    find: Callable[[Path], list[Path]] | None = None
    """For layouts whose sequences are files, not folders (OxIOD's syn/imuN.csv): the root's sequences.
    Then ``detect`` takes the root, ``read`` takes (path, root), and a sequence's name is ``name(path, root)``."""
    name: Callable[[Path, Path], str] | None = None


READERS: dict[str, Reader] = {
    "ronin": Reader(ronin.is_ronin_sequence, ronin.read_ronin, f"{ronin.INFO} and {ronin.DATA}"),
    "euroc": Reader(euroc.is_euroc_sequence, euroc.read_euroc, str(euroc.IMU)),
    "ridi": Reader(ridi.is_ridi_sequence, ridi.read_ridi, str(ridi.DATA)),
    "imunet": Reader(ridi.is_ridi_sequence, ridi.read_imunet, str(ridi.DATA)),
    "tlio": Reader(tlio.is_tlio_sequence, tlio.read_tlio, tlio.DATA),
    "rnin": Reader(rnin.is_rnin_sequence, rnin.read_rnin, rnin.DATA),
    "ckanio": Reader(canonical.is_canonical_sequence, canonical.read_canonical, canonical.DATA),
    "foot": Reader(foot.is_foot_sequence, foot.read_foot_walk, f"{foot.IMU} and {foot.MOCAP}"),
    "oxiod": Reader(oxiod.is_oxiod_root, lambda p, root: oxiod.read_oxiod(p, root, "oxiod"),
                    "<placement>/<dataK>/syn/imuN.csv and viN.csv", oxiod.find_oxiod, oxiod.oxiod_name),
    "oxiod-mag": Reader(oxiod.is_oxiod_root, lambda p, root: oxiod.read_oxiod(p, root, "oxiod-mag"),
                        "<placement>/<dataK>/syn/imuN.csv and viN.csv", oxiod.find_oxiod, oxiod.oxiod_name),
    "oxiod-rig": Reader(oxiod.is_oxiod_root, lambda p, root: oxiod.read_oxiod(p, root, "oxiod-rig"),
                        "<placement>/<dataK>/syn/imuN.csv and viN.csv", oxiod.find_oxiod, oxiod.oxiod_name),
}
AUTO_KINDS = [k for k in READERS if k not in ("oxiod-mag", "oxiod-rig")]
"""What a bare PATH is tried as (oxiod-mag and oxiod-rig are only ever asked for by name)."""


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


def sequence_folders(root: Path, kind: str, quiet: bool = False) -> tuple[str, list[Path]]:
    """The sequence folders under ``root`` and the reader kind they match. Sub-folders that are not
    sequences of that layout are skipped with one warning that names them and says what they lack
    (``skipped_folders``); hidden and ``_``-prefixed folders are never sequences and pass unmentioned."""
    if not root.is_dir():
        raise DataError(root, "dataset folder does not exist")
    subdirs = sorted(p for p in root.iterdir() if p.is_dir())
    kinds = [kind] if kind != "auto" else AUTO_KINDS
    for k in kinds:
        detect = READERS[k].detect
        if READERS[k].find is not None:  # a layout of sequence files
            found = READERS[k].find(root)
            if found:
                return k, found
            continue
        found = [p for p in subdirs if detect(p)] or ([root] if detect(root) else [])
        if found:
            skipped = skipped_folders(root, k, found)
            if skipped and not quiet:
                names = ", ".join(p.name for p in skipped[:5]) + (f" and {len(skipped) - 5} more" if len(skipped) > 5 else "")
                warn(root, f"skipped {len(skipped)} folder(s) that are not {k} sequences (each needs "
                           f"{READERS[k].needs}): {names}")
            return k, found
    wanted = " or ".join(kinds)
    raise DataError(root, f"no sequence folders in the {wanted} layout found (looked in {len(subdirs)} sub-folders)")


def sequence_name(kind: str, path: Path, root: Path) -> str:
    """A sequence's name within its dataset: its folder's name, or the layout's own (OxIOD: from the path)."""
    reader = READERS[kind]
    return reader.name(path, root) if reader.name is not None else path.name


def skipped_folders(root: Path, kind: str, found: list[Path]) -> list[Path]:
    """Sub-folders of ``root`` that the ``kind`` layout does not read (not hidden, not ``_``-prefixed)."""
    if found == [root] or READERS[kind].find is not None:
        return []
    keep = set(found)
    return [p for p in sorted(root.iterdir()) if p.is_dir() and p not in keep and not p.name.startswith((".", "_"))]


def resolved_spec(spec: str | DataSpec) -> str:
    """The spec with its path made absolute (done once, when a run is planned, so that a run's data can be found
    from any directory later). A bare PATH stays bare."""
    s = DataSpec.parse(spec) if isinstance(spec, str) else spec
    path = str(Path(s.path).expanduser().resolve())
    return path if s.kind == "auto" else f"{s.kind}:{path}"


def dataset_identity(spec: str | DataSpec) -> str:
    """What makes two runs' walks the same data: for a generated synthetic dataset its manifest (synthetic.json:
    generator version, seed, settings), so each matrix folder's own copy counts as the same data; otherwise the
    spec with its path made absolute."""
    s = DataSpec.parse(spec) if isinstance(spec, str) else spec
    manifest = Path(s.path) / MANIFEST
    if manifest.is_file():
        try:
            return "synthetic:" + json.dumps(json.loads(manifest.read_text()), sort_keys=True)
        except (OSError, ValueError):
            pass
    return resolved_spec(s)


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
                 progress: Callable[[int, int], None] | None = None,
                 rate_hz: float | None = None) -> list[ImuSequence]:
    """Read every sequence (or only ``names``) of a dataset, sorted by name; at ``rate_hz`` when given
    (a run's ``windows.rate_hz``: ckanio/data/resample.py), else at each sequence's native rate."""
    spec = DataSpec.parse(spec) if isinstance(spec, str) else spec
    root = Path(spec.path)
    kind = "ronin" if spec.kind == "synthetic" else spec.kind
    if spec.kind == "synthetic":
        require_synthetic(root)
    kind, folders = sequence_folders(root, kind)
    reader = READERS[kind]
    if names is not None:
        by_name = {sequence_name(kind, p, root): p for p in folders}
        missing = [n for n in names if n not in by_name]
        if missing:
            raise DataError(root, f"sequences not found: {', '.join(missing[:5])}")
        folders = [by_name[n] for n in names]
    out = []
    for i, folder in enumerate(folders):
        seq = reader.read(folder, root) if reader.find is not None else reader.read(folder)
        out.append(to_rate(seq, rate_hz))
        if progress:
            progress(i + 1, len(folders))
    return out
