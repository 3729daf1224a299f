"""ckanio's own layout, what ``workbench data convert`` writes: ``<seq>/sequence.h5`` holding an
ImuSequence as is (datasets t, gyro, acc, q_world_device (wxyz), p_world, optional v_world;
units and frames as in ckanio.data.sequence; attrs name, source format)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ckanio.data.sequence import ImuSequence
from ckanio.utils.errors import DataError

DATA = "sequence.h5"
KEYS = ("t", "gyro", "acc", "q_world_device", "p_world")


def is_canonical_sequence(folder: Path) -> bool:
    return (folder / DATA).is_file()


def write_canonical(seq: ImuSequence, folder: str | Path) -> Path:
    import h5py

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / (DATA + ".tmp")
    with h5py.File(tmp, "w") as f:
        for key in KEYS:
            f[key] = getattr(seq, key)
        if seq.v_world is not None:
            f["v_world"] = seq.v_world
        f.attrs["name"] = seq.name
        f.attrs["meta"] = json.dumps(seq.meta)
    tmp.replace(folder / DATA)
    return folder


def read_canonical(folder: str | Path) -> ImuSequence:
    import h5py

    path = Path(folder) / DATA
    try:
        with h5py.File(path, "r") as f:
            missing = [k for k in KEYS if k not in f]
            if missing:
                raise DataError(path, f"missing key '{missing[0]}'")
            arrays = {k: np.asarray(f[k][()], dtype=np.float64) for k in (*KEYS, "v_world") if k in f}
            meta = json.loads(f.attrs.get("meta", "{}"))
    except DataError:
        raise
    except (OSError, ValueError, KeyError, RuntimeError, json.JSONDecodeError) as e:
        raise DataError(path, f"cannot read HDF5 ({e.__class__.__name__}: {e})") from None
    return ImuSequence(name=Path(folder).name, source=str(path), meta={**meta, "converted": True}, **arrays).validate()
