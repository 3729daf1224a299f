"""The real foot-mounted walk (../shared/data/foot_walk_38s; skipped when absent).

Measured: 7,924 samples at 204.8 Hz (38.7 s), marker-midpoint path 43.5 m (the heel path is
about 46 m); the fitted IMU->foot rotation explains the gyro to 1.36 rad/s RMS of 4.07 rad/s
(marker-derived angular velocity is noisy); in stance (|gyro| < 0.2 rad/s, 27 % of samples) the
world-frame specific force is (-0.09, 0.03, 9.84) m/s^2: gravity points up, as it must.
"""

import numpy as np
import pytest
from conftest import SHARED

from ckanio.data.dataset import load_dataset
from ckanio.data.formats.foot import read_foot_walk
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import quat_rotate

FOOT = SHARED / "data" / "foot_walk_38s"
pytestmark = [pytest.mark.shared, pytest.mark.skipif(not FOOT.is_dir(), reason="../shared/data/foot_walk_38s is absent")]


def test_reads_with_units_converted_and_a_plausible_orientation():
    s = read_foot_walk(FOOT)
    assert s.n == 7924 and abs(s.rate_hz - 204.8) < 1e-6
    assert 40 < np.linalg.norm(np.diff(s.p_world, axis=0), axis=1).sum() < 50  # metres, not mm
    assert np.abs(s.gyro).max() < 20  # rad/s, not deg/s
    still = np.linalg.norm(s.gyro, axis=1) < 0.2
    f = quat_rotate(s.q_world_device[still], s.acc[still]).mean(0)
    assert abs(f[2] - 9.81) < 0.2 and np.hypot(f[0], f[1]) < 0.3
    assert s.meta["gyro_fit_rms_rad_s"] < 0.5 * np.sqrt(np.mean(np.sum(s.gyro ** 2, 1)))
    assert read_foot_walk(FOOT, side="right").n == s.n
    assert load_dataset(f"foot:{FOOT.parent}", names=[FOOT.name])[0].n == s.n


def test_missing_file_is_a_data_error(tmp_path):
    with pytest.raises(DataError, match="does not exist"):
        read_foot_walk(tmp_path)
