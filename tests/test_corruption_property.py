"""Property: random corruptions of valid files never raise anything but the project's DataError
(or load, when the corruption happens to leave a valid file)."""

import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ckanio.data.dataset import READERS
from ckanio.data.synthetic.generate import (
    SynthConfig,
    synthesize,
    write_recording_ronin,
)
from ckanio.data.synthetic.layouts import (
    write_recording_euroc,
    write_recording_ridi,
    write_recording_rnin,
    write_recording_tlio,
)
from ckanio.utils.errors import DataError

REC = synthesize(9, SynthConfig(duration_s=3.0))
LAYOUTS = {
    "ronin": (lambda f: write_recording_ronin(REC, f, SynthConfig().noise, 9), "data.hdf5"),
    "ridi": (lambda f: write_recording_ridi(REC, f), "processed/data.csv"),
    "tlio": (lambda f: write_recording_tlio(REC, f), "imu0_resampled.npy"),
    "rnin": (lambda f: write_recording_rnin(REC, f), "SenseINS.csv"),
    "euroc": (lambda f: write_recording_euroc(REC, f), "mav0/imu0/data.csv"),
}




@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    root = tmp_path_factory.mktemp("orig")
    return {k: writer(root / k) for k, (writer, _) in LAYOUTS.items()}


corruption = st.tuples(
    st.sampled_from(["truncate", "flip", "delete_lines", "zero_fill"]),
    st.floats(0.0, 1.0), st.integers(1, 64), st.integers(0, 2**32 - 1))


def corrupt(path: Path, how: str, where: float, size: int, seed: int) -> None:
    data = bytearray(path.read_bytes())
    i = int(where * max(len(data) - 1, 0))
    rng = np.random.default_rng(seed)
    if how == "truncate":
        data = data[:i]
    elif how == "flip":
        for j in rng.integers(0, len(data), size):
            data[j] = int(rng.integers(0, 256))
    elif how == "delete_lines":
        lines = bytes(data).split(b"\n")
        keep = [l for k, l in enumerate(lines) if not (i % max(len(lines), 1) <= k < i % max(len(lines), 1) + size)]
        data = bytearray(b"\n".join(keep))
    else:
        data[i:i + size * 16] = bytes(min(size * 16, len(data) - i))
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("kind", list(LAYOUTS))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(c=corruption)
def test_random_corruption_gives_only_data_errors(kind, c, originals, tmp_path_factory):
    folder = tmp_path_factory.mktemp(kind) / "seq"
    shutil.copytree(originals[kind], folder)
    corrupt(folder / LAYOUTS[kind][1], *c)
    try:
        READERS[kind][1](folder)
    except DataError as e:
        assert str(folder) in str(e)


@pytest.mark.parametrize("kind", list(LAYOUTS))
def test_the_uncorrupted_files_load(kind, originals):
    seq = READERS[kind][1](originals[kind])
    assert seq.n > 250 and np.isfinite(seq.acc).all()
