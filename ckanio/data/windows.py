"""Fixed-length IMU windows and their velocity targets (RoNIN's ResNet protocol by default).

A window starting at frame s holds features[s : s+W] (W = 200 samples = 1 s at 200 Hz) and its
target is the mean velocity over the window,

    v = (p[s+W] - p[s]) / (t[s+W] - t[s])        (m/s, world frame; x-y only by default)

Windows are views into one concatenated (N_total, 6) float32 feature array built once; a batch
gathers only its own B x W x 6 samples, so no epoch copies the dataset.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Annotated, Iterator, Sequence

import numpy as np
import torch
import tyro  # only its markers: which fields the generated CLI leaves out

from ckanio.data.sequence import ImuSequence
from ckanio.utils.errors import DataError


@dataclass
class WindowConfig:
    window: int = 200
    """Samples per window (1 s at 200 Hz)."""
    rate_hz: float | None = 200.0
    """Every sequence is brought to this rate before windowing (ckanio/data/resample.py: linear, slerp for the
    orientation, low-passed when going down); None keeps each dataset's native rate (runs before 2026-12-16)."""
    stride: int = 10
    """Frames between window starts."""
    target_dim: int = 2
    """2: horizontal velocity (vx, vy); 3: full 3-D velocity."""
    remove_gravity: bool = False
    """Subtract g from world-frame acc z (the paper's "w/o gravity" ablation)."""
    amplitude_horizon_s: float | None = None
    """Seconds: divide the acceleration's deviation from gravity by the walker's own RMS over the last this many
    seconds (ckanio/data/walk_amplitude.py: the walker's amplitude out, its changes with speed kept; causal, so the
    stream computes the same). None: as recorded."""
    amplitude_axes: str = "all"
    """With ``amplitude_horizon_s``: the walker's RMS over the three axes ("all") or over the vertical only
    ("vertical": the walk's bounce, ckanio/data/walk_amplitude.py; what ``--model-args amplitude bounce`` reads)."""
    frame_targets: Annotated[bool, tyro.conf.Suppress] = False
    """Set by the run plan from the protocol, not by users. Per-frame velocity targets (B, W, D) instead of the window mean (B, D): RoNIN's
    sequence-to-sequence protocol for its LSTM and TCN (``TrainConfig.protocol = "sequence"``)."""
    forward_axis: Annotated[bool, tyro.conf.Suppress] = False
    """Set by the run plan from the model, not by users. Three more input channels: the device's y axis (the top
    of a portrait phone, its forward axis when held in front) in the world frame, for a model that takes its
    heading from it (``pdr``); an input is then (9, ...)."""
    device_heading: Annotated[bool, tyro.conf.Suppress] = False
    """Set by the run plan from the model, not by users. Three more input channels, last: the device's heading (where
    the top of the phone faces, by its orientation's twist about z; ckanio/utils/geometry.py ``device_heading``) as a
    world-frame horizontal unit vector, for a model in the device's heading frame (``--model-args frame device``)."""
    history: Annotated[int, tyro.conf.Suppress] = 1
    """Set by the run plan from the model, not by users. Windows per model input: the target window and the ``history - 1`` windows before it, end
    to end (RNIN's sequence of windows); an input is then (6, history * window). Samples before a
    sequence's start repeat its first sample. The windows and targets themselves do not change."""

    def to_dict(self) -> dict:
        return asdict(self)


def input_channels(forward_axis: bool = False, device_heading: bool = False) -> int:
    """A model input's channels: 6 (gyro, acc), 3 more for the forward axis, 3 more for the device's heading."""
    return 6 + 3 * bool(forward_axis) + 3 * bool(device_heading)


def require_window(seq: ImuSequence, window: int) -> None:
    """DataError naming the sequence's file when it cannot hold one window and its target."""
    if seq.n <= window:
        raise DataError(seq.source or seq.name, f"sequence has {seq.n} samples, shorter than one window ({window} + 1)")


def frame_velocity(seq: ImuSequence, target_dim: int) -> np.ndarray:
    """(N, D) ground-truth velocity at every frame, m/s: central differences of the positions
    (one-sided at the ends), the per-frame target of RoNIN's sequence protocol."""
    return np.gradient(seq.p_world[:, :target_dim], seq.t, axis=0)


def window_targets(seq: ImuSequence, window: int, target_dim: int) -> np.ndarray:
    """(N - W, D) mean velocity of the window starting at each frame."""
    dp = seq.p_world[window:, :target_dim] - seq.p_world[:-window, :target_dim]
    dt = (seq.t[window:] - seq.t[:-window])[:, None]
    return dp / dt


class WindowSet:
    """All windows of some sequences. Index i -> (sequence, start frame)."""

    def __init__(self, sequences: Sequence[ImuSequence], cfg: WindowConfig) -> None:
        self.cfg = cfg
        self.names = [s.name for s in sequences]
        feats, targets, frames, starts, seq_ids, offsets = [], [], [], [], [], [0]
        for k, seq in enumerate(sequences):
            require_window(seq, cfg.window)
            local = np.arange(0, seq.n - cfg.window, cfg.stride)
            feats.append(seq.features(cfg.remove_gravity, cfg.forward_axis, cfg.device_heading, cfg.amplitude_horizon_s,
                                      cfg.amplitude_axes))
            targets.append(window_targets(seq, cfg.window, cfg.target_dim)[local].astype(np.float32))
            if cfg.frame_targets:
                frames.append(frame_velocity(seq, cfg.target_dim).astype(np.float32))
            starts.append(offsets[-1] + local)
            seq_ids.append(np.full(local.shape, k))
            offsets.append(offsets[-1] + seq.n)
        self.features = np.concatenate(feats)        # (N_total, 6) float32
        self.targets = np.concatenate(targets)       # (M, D) float32, window means
        self.frame_v = np.concatenate(frames) if frames else None  # (N_total, D) per-frame velocity
        self.starts = np.concatenate(starts)         # (M,) start row in self.features
        self.seq_ids = np.concatenate(seq_ids)       # (M,) which sequence
        self.offsets = np.asarray(offsets)           # (S+1,) first row of each sequence
        self._arange = np.arange(-(cfg.history - 1) * cfg.window, cfg.window)

    def __len__(self) -> int:
        return int(self.starts.shape[0])

    def local_starts(self, seq_id: int) -> np.ndarray:
        """Start frames (within the sequence) of sequence ``seq_id``'s windows."""
        return self.starts[self.seq_ids == seq_id] - self.offsets[seq_id]

    def channel_stats(self, xy: str = "per-channel") -> tuple[np.ndarray, np.ndarray]:
        """Per-channel mean and std (C,) over every sample the windows cover. ``xy="pooled"``: the x and y channel
        of every world vector (channels 3j, 3j+1) get mean 0 and one std sqrt(mean(x^2 + y^2) / 2), so that
        standardising commutes with a rotation about z (the yaw augmentation); z keeps its own."""
        mean, std = self.features.mean(axis=0), self.features.std(axis=0)
        if xy == "pooled":
            for j in range(0, self.features.shape[1] - 1, 3):
                pair = self.features[:, j:j + 2].astype(np.float64)
                mean[j:j + 2] = 0.0
                std[j:j + 2] = np.sqrt((pair ** 2).sum(axis=1).mean() / 2)
        elif xy != "per-channel":
            raise ValueError(f"xy statistics must be 'per-channel' or 'pooled', got {xy!r}")
        return mean, std + 1e-6

    def gather(self, idx: np.ndarray, yaw: np.ndarray | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Windows ``idx`` as x (B, 6, H W) and y (B, D) tensors (H = cfg.history), optionally
        yawed by ``yaw`` (B,) rad."""
        rows = self.starts[idx][:, None] + self._arange                # (B, H W)
        if self.cfg.history > 1:  # history before a sequence's first sample repeats that sample
            rows = np.maximum(rows, self.offsets[self.seq_ids[idx]][:, None])
        x = self.features[rows]                                        # (B, H W, 6), a copy of B windows only
        if self.frame_v is not None:                                   # (B, W, D) per-frame targets
            y = self.frame_v[self.starts[idx][:, None] + self._arange[-self.cfg.window:]]
        else:
            y = self.targets[idx].copy()                               # (B, D)
        if yaw is not None:
            x, y = rotate_yaw(x, y, yaw)
        return torch.from_numpy(np.ascontiguousarray(x.transpose(0, 2, 1))), torch.from_numpy(y)

    def batches(self, batch_size: int, rng: np.random.Generator | None = None, augment: bool = False,
                limit: int | None = None) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
        """Iterate over (x, y) batches; shuffled and yaw-augmented when ``rng`` is given.
        ``limit`` caps the windows per pass (a random subset when shuffled)."""
        order = rng.permutation(len(self)) if rng is not None else np.arange(len(self))
        if limit is not None:
            order = order[:limit]
        for i in range(0, len(order), batch_size):
            idx = order[i:i + batch_size]
            yaw = rng.uniform(0, 2 * np.pi, len(idx)) if (augment and rng is not None) else None
            yield self.gather(idx, yaw)


    def group_anchors(self, group: int) -> np.ndarray:
        """Window indices i from which ``group`` windows laid end to end (starts i, i + window, ...) stay in one
        sequence: the groups of the displacement loss (TrainConfig.loss "displacement"). Needs window % stride == 0."""
        k = self.cfg.window // self.cfg.stride
        last = np.arange(len(self)) + (group - 1) * k
        ok = last < len(self)
        i = np.flatnonzero(ok)
        same = (self.seq_ids[last[ok]] == self.seq_ids[i]) & (self.starts[last[ok]] - self.starts[i] ==
                                                              (group - 1) * self.cfg.window)
        return i[same]

    def group_batches(self, batch_size: int, group: int, rng: np.random.Generator, augment: bool = False,
                      limit: int | None = None) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
        """Shuffled batches of ``batch_size // group`` groups of ``group`` consecutive windows laid end to end:
        x (G B, C, L) in group order, y (B, G, D); one yaw per group (the walk turned as a whole). ``limit`` caps the
        windows per pass."""
        k = self.cfg.window // self.cfg.stride
        anchors = rng.permutation(self.group_anchors(group))
        if limit is not None:
            anchors = anchors[:max(1, limit // group)]
        per = max(1, batch_size // group)
        for i in range(0, len(anchors), per):
            a = anchors[i:i + per]
            idx = (a[:, None] + k * np.arange(group)[None]).reshape(-1)
            yaw = np.repeat(rng.uniform(0, 2 * np.pi, len(a)), group) if augment else None
            x, y = self.gather(idx, yaw)
            yield x, y.reshape(len(a), group, -1)


def rotate_yaw(x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotate windows about world z. x: (B, W, 3K) world vectors [gyro_w, acc_w (, forward axis)]; y: (B, D)
    or (B, W, D), D >= 2; yaw: (B,)."""
    c, s = np.cos(yaw).astype(np.float32), np.sin(yaw).astype(np.float32)
    x = x.copy()
    for j in range(0, x.shape[2], 3):  # the x-y pair of every world vector
        a, b = x[:, :, j].copy(), x[:, :, j + 1].copy()
        x[:, :, j] = c[:, None] * a - s[:, None] * b
        x[:, :, j + 1] = s[:, None] * a + c[:, None] * b
    y = y.copy()
    cy, sy = (c, s) if y.ndim == 2 else (c[:, None], s[:, None])
    a, b = y[..., 0].copy(), y[..., 1].copy()
    y[..., 0] = cy * a - sy * b
    y[..., 1] = sy * a + cy * b
    return x, y


def split_sequences(names: Sequence[str], seed: int = 0, ratios: tuple[int, int, int] = (8, 1, 1),
                    test: Sequence[str] | None = None) -> dict[str, list[str]]:
    """Deterministic train/val/test split by sequence (not by window, so no test frame is seen).

    Names are sorted, then permuted with ``seed``; val and test each get at least one sequence.
    ``test`` fixes the test split (a dataset's own list, e.g. walks of unseen subjects); the seed
    then divides only the others into train and val (ratios[0] : ratios[1])."""
    names = sorted(names)
    if test is not None:
        test = sorted(test)
        missing = [t for t in test if t not in names]
        if missing:
            raise ValueError(f"the fixed test split names sequences that are not there: {', '.join(missing[:5])}")
        rest = [n for n in names if n not in set(test)]
        if len(rest) < 2 or not test:
            raise ValueError(f"a fixed test split needs at least 1 test and 2 other sequences, got {len(test)} and {len(rest)}")
        order = [rest[i] for i in np.random.default_rng(seed).permutation(len(rest))]
        n_val = max(1, int(round(len(rest) * ratios[1] / (ratios[0] + ratios[1]))))
        return {"train": sorted(order[n_val:]), "val": sorted(order[:n_val]), "test": test}
    if len(names) < 3:
        raise ValueError(f"need at least 3 sequences for a train/val/test split, got {len(names)}")
    order = [names[i] for i in np.random.default_rng(seed).permutation(len(names))]
    total = sum(ratios)
    n_test = max(1, int(round(len(names) * ratios[2] / total)))
    n_val = max(1, int(round(len(names) * ratios[1] / total)))
    return {"train": sorted(order[n_val + n_test:]), "val": sorted(order[:n_val]),
            "test": sorted(order[n_val:n_val + n_test])}
