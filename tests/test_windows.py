"""Windows, targets, yaw augmentation and splits."""

import numpy as np
import pytest

from ckanio.data.dataset import load_dataset
from ckanio.data.windows import WindowConfig, WindowSet, rotate_yaw, split_sequences
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import quat_from_yaw, quat_mul


@pytest.fixture(scope="module")
def seqs(tiny_dataset):
    return load_dataset(f"ronin:{tiny_dataset}")


def test_shapes_and_targets(seqs):
    ws = WindowSet(seqs[:2], WindowConfig())
    x, y = ws.gather(np.array([0, 5, len(ws) - 1]))
    assert x.shape == (3, 6, 200) and y.shape == (3, 2)
    # window 5 of sequence 0 starts at frame 50: target is the mean velocity over frames 50..250
    s = seqs[0]
    expect = (s.p_world[250, :2] - s.p_world[50, :2]) / (s.t[250] - s.t[50])
    np.testing.assert_allclose(y[1].numpy(), expect, rtol=1e-5)
    np.testing.assert_allclose(x[1].numpy(), s.features()[50:250].T)
    # every start leaves room for the window and the end frame of the target
    n0 = (ws.seq_ids == 0).sum()
    assert ws.local_starts(0)[-1] + 200 < s.n and n0 == len(range(0, s.n - 200, 10))
    assert WindowSet(seqs[:1], WindowConfig(target_dim=3)).targets.shape[1] == 3


def test_yaw_augmentation_equals_rotating_the_world(seqs):
    """Rotating features and targets by yaw equals recomputing them in a yawed world frame."""
    s = seqs[0]
    yaw = 0.7
    ws = WindowSet([s], WindowConfig())
    x, y = ws.gather(np.arange(4), yaw=np.full(4, yaw))
    rotated = type(s)(s.name, s.t, s.gyro, s.acc, quat_mul(quat_from_yaw(yaw), s.q_world_device),
                      s.p_world @ np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]).T)
    x2, y2 = WindowSet([rotated], WindowConfig()).gather(np.arange(4))
    np.testing.assert_allclose(x.numpy(), x2.numpy(), atol=1e-4)
    np.testing.assert_allclose(y.numpy(), y2.numpy(), atol=1e-5)
    xa, ya = rotate_yaw(np.ones((2, 3, 6), np.float32), np.ones((2, 2), np.float32), np.array([0.0, np.pi]))
    np.testing.assert_allclose(ya, [[1, 1], [-1, -1]], atol=1e-6)


def test_batches_gather_views_not_dataset_copies(seqs):
    ws = WindowSet(seqs, WindowConfig())
    feats = ws.features
    rng = np.random.default_rng(0)
    seen = 0
    for x, y in ws.batches(128, rng, augment=True):
        seen += len(y)
        assert x.shape[0] <= 128
    assert seen == len(ws) and ws.features is feats  # the feature array is built once and reused
    assert sum(1 for _ in ws.batches(100, rng, limit=250)) == 3


def test_split_is_deterministic_disjoint_and_by_sequence():
    names = [f"s{i:02d}" for i in range(20)]
    a, b = split_sequences(names, 3), split_sequences(list(reversed(names)), 3)
    assert a == b
    assert (len(a["train"]), len(a["val"]), len(a["test"])) == (16, 2, 2)
    assert set(a["train"]) | set(a["val"]) | set(a["test"]) == set(names)
    assert not set(a["train"]) & set(a["test"])
    assert split_sequences(names, 4) != a


def test_sequence_shorter_than_a_window(seqs):
    s = seqs[0]
    short = type(s)(s.name, s.t[:150], s.gyro[:150], s.acc[:150], s.q_world_device[:150], s.p_world[:150], source="x.hdf5")
    with pytest.raises(DataError, match="shorter than one window"):
        WindowSet([short], WindowConfig())


def test_history_prepends_the_windows_before_and_repeats_the_first_sample(seqs):
    plain = WindowSet(seqs[:2], WindowConfig())
    ws = WindowSet(seqs[:2], WindowConfig(history=3))
    assert len(ws) == len(plain) and np.array_equal(ws.targets, plain.targets)  # same windows, same targets
    s0, s1 = seqs[0].features(), seqs[1].features()
    first_of_1 = int(np.flatnonzero(ws.seq_ids == 1)[0])
    idx = np.array([0, 50, first_of_1 + 2])                       # starts 0, 500 (seq 0) and 20 (seq 1)
    x, y = ws.gather(idx)
    xp, yp = plain.gather(idx)
    assert x.shape == (3, 6, 600)
    np.testing.assert_array_equal(x[:, :, -200:], xp)             # the last 200 samples are the window
    np.testing.assert_allclose(x[1].numpy(), s0[100:700].T)       # window at 500 with the 400 before it
    # before a sequence's first sample: that sample repeated, never the previous sequence's data
    np.testing.assert_allclose(x[0, :, :400].numpy(), np.repeat(s0[:1].T, 400, axis=1))
    np.testing.assert_allclose(x[2, :, :380].numpy(), np.repeat(s1[:1].T, 380, axis=1))
    np.testing.assert_allclose(x[2, :, 380:].numpy(), s1[:220].T)


def test_frame_targets_are_per_frame_velocities_whose_mean_is_the_window_target(seqs):
    cfg = WindowConfig(window=400, stride=100, frame_targets=True)
    ws = WindowSet(seqs[:1], cfg)
    x, y = ws.gather(np.arange(5))
    assert x.shape == (5, 6, 400) and y.shape == (5, 400, 2)
    s = seqs[0]
    np.testing.assert_allclose(y[1, 10].numpy(), (s.p_world[111, :2] - s.p_world[109, :2]) / (s.t[111] - s.t[109]), rtol=1e-4)
    # the mean of the per-frame velocities is the window's mean velocity (up to the end frames)
    np.testing.assert_allclose(y.numpy().mean(1), ws.targets[:5], atol=0.02)
    # yaw augmentation rotates every frame's velocity like the window target
    yaw = np.array([0.3, 1.0, 2.0, -1.0, 3.0])
    xr, yr = rotate_yaw(x.numpy().transpose(0, 2, 1), y.numpy(), yaw)
    _, ywin = rotate_yaw(x.numpy().transpose(0, 2, 1), y.numpy().mean(1), yaw)
    np.testing.assert_allclose(yr.mean(1), ywin, atol=1e-5)
