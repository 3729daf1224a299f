"""Synthetic pedestrian recordings: body motion + device placement + phone IMU, seeded.

``synthesize(seed, cfg)`` returns a :class:`SyntheticRecording` holding both the ideal
(noise-free) signals and what a phone would log; ``write_dataset`` writes many of them in the
RoNIN layout so the default pipeline reads them through the real RoNIN reader.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from ckanio.data.formats.ronin import write_ronin
from ckanio.data.sequence import ImuSequence
from ckanio.data.synthetic.motion import BodyMotion, MotionConfig, walker_motion
from ckanio.data.synthetic.placement import hand_rotation, hand_transmission, placement_schedule, shake_gain
from ckanio.data.synthetic.versions import VERSION_CONFIGS, complete
from ckanio.data.synthetic.sensor import (
    NoiseConfig,
    SensorErrors,
    corrupt,
    game_rotation_vector,
    ideal_acc,
    ideal_gyro,
    walking_vibration,
)
from ckanio.storage.ownership import (
    MARKER,
    check_output_dir,
    claim_dir,
    is_owned,
    relabel,
    remove_owned,
)
from ckanio.utils.dictdiff import dict_diff
from ckanio.utils.errors import OutputError
from ckanio.utils.geometry import (
    GRAVITY_M_S2,
    quat_conj,
    quat_from_yaw,
    quat_mul,
    quat_rotate,
)

GENERATOR_VERSION = 4
"""The default world since 2026-12-17: version 4 (walkers.py, turning.py, hand.py: a walker population, curving paths,
a rocking hand that passes on only a part of the trunk's motion; calibrated on the shared OxIOD walks, closer to them
than version 2 on every realism distance: benchmarks/realism.json). Versions 1-3 write their walks bit for bit
(``SynthConfig.of(2)``, ``workbench data synth --version 2``, ``workbench demo --synthetic.version 2``); version 2
(motion.py, placement.py) was the default from 2026-12-16 and is the world of benchmark v3 and of every figure
measured before the switch. A manifest records the version its walks were written with, so a cached dataset of
another version is reported as differing, never silently replaced; datasets of every version read alike (the RoNIN
layout)."""
MANIFEST = "synthetic.json"


@dataclass
class SynthConfig:
    duration_s: float = 120.0
    """Length of each sequence."""
    rate_hz: float = 200.0
    """IMU and ground-truth rate."""
    motion: MotionConfig = field(default_factory=MotionConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    placement_segment_s: tuple[float, float] = (15.0, 45.0)
    """Each placement lasts between these many seconds before the device is moved."""
    placements: tuple[str, ...] | None = None
    """Placements to draw from (None: all of ckanio.data.synthetic.placement.PLACEMENTS)."""
    version: int = GENERATOR_VERSION
    """Gait model: 2 (calibrated against real walks) or 1 (the world before 2026-12-16)."""

    def to_dict(self) -> dict:
        d = asdict(self)
        if self.version == 1:  # version 1's manifests had neither field: cached v1 datasets still match
            d.pop("version")
            d["motion"].pop("preferred_speed_m_s")
            for key in ("vibration_acc_m_s2", "vibration_gyro_rad_s"):
                d["noise"].pop(key)
        return d

    @staticmethod
    def of(version: int, **overrides) -> "SynthConfig":
        """Generator ``version``'s world (its noise levels and gait, frozen in versions.py) with any field overridden."""
        return replace(SynthConfig.from_dict({"version": version}), **overrides)

    @staticmethod
    def v1(**overrides) -> "SynthConfig":
        """Version 1's world with any field overridden."""
        return SynthConfig.of(1, **overrides)

    @staticmethod
    def from_dict(d: dict) -> "SynthConfig":
        """Missing fields come from the frozen configuration of the version ``d`` names (1 where it names none),
        never from today's defaults (ckanio/data/synthetic/versions.py)."""
        d = complete(d)
        d["motion"] = MotionConfig(**{**d["motion"], "preferred_speed_m_s": tuple(d["motion"]["preferred_speed_m_s"])})
        d["noise"] = NoiseConfig(**d["noise"])
        d["placement_segment_s"] = tuple(d["placement_segment_s"])
        if d.get("placements") is not None:
            d["placements"] = tuple(d["placements"])
        return SynthConfig(**d)


@dataclass
class SyntheticSpec:
    """The walks an explicit generation step writes (``workbench demo``, ``workbench data synth``)."""
    n_sequences: int = 30
    """Number of walks."""
    seed: int = 0
    """Generator seed (walk i uses seed * 100003 + i)."""
    duration_s: float = 120.0
    """Seconds per walk."""
    version: int = GENERATOR_VERSION
    """Generator version (ckanio/data/synthetic/versions.py): 4 the default (version 3 with steadier hands), 5 version 4
    with the surge in the inverted pendulum's phase (as the real walks'), 6 version 5 with walkers who slow in turns
    and keep stepping, 7 version 6 with a wider spread of hands, 8 version 6 with a wider spread of hands in
    rotation, 9 version 6 with walkers who change speed by their step length more than their cadence, 3 the world
    first calibrated on the OxIOD walks, 2 the default before 2026-12-17."""

    def folder_name(self, version: int | None = None) -> str:
        """A cache folder name that differs whenever the walks differ (so no cache is ever replaced); version 1's
        folders kept their old names."""
        version = self.version if version is None else version
        suffix = "" if version == 1 else f"-v{version}"
        return f"synthetic-{self.n_sequences}x{self.duration_s:g}s-seed{self.seed}{suffix}"


@dataclass
class SyntheticRecording:
    name: str
    body: BodyMotion
    q_world_device: np.ndarray   # (N, 4) true attitude
    gyro_true: np.ndarray        # (N, 3) rad/s, device frame, noise free
    acc_true: np.ndarray         # (N, 3) m/s^2, device frame, noise free, gravity included
    gyro_meas: np.ndarray        # (N, 3) as the phone logs it (uncalibrated)
    acc_meas: np.ndarray         # (N, 3)
    q_game: np.ndarray           # (N, 4) game-rotation-vector-like estimate
    errors: SensorErrors
    schedule: list[dict]         # placements over time
    device: BodyMotion | None = None
    """The phone's own motion where it differs from the body's (version 2: the hand, thigh or arm it rides on).
    The IMU feels the device; the ground truth written is the body's, as RoNIN's Tango on a harness measures
    the walker and not the phone (a thigh or a swinging arm would add +-0.5-1 m/s at half the step frequency
    to every target)."""

    @property
    def t(self) -> np.ndarray:
        return self.body.t

    def true_sequence(self) -> ImuSequence:
        """Noise-free IMU with the true attitude and the device's own trajectory (for physics checks)."""
        moving = self.device or self.body
        return ImuSequence(self.name, self.t, self.gyro_true, self.acc_true, self.q_world_device,
                           moving.p_world, moving.v_world, source=f"synthetic:{self.name}")


def _with_offset(body: BodyMotion, offset_walker: np.ndarray, dt: float) -> BodyMotion:
    """The device's own motion: the body's plus its walker-frame offset turned by the heading (version 2)."""
    e = quat_rotate(quat_from_yaw(body.heading), offset_walker)
    v_e = np.gradient(e, dt, axis=0, edge_order=2)
    v = body.v_world + v_e
    return replace(body, p_world=body.p_world + e - e[:1], v_world=v,
                   a_world=body.a_world + np.gradient(v_e, dt, axis=0, edge_order=2))


def synthesize(seed: int, cfg: SynthConfig | None = None, name: str | None = None) -> SyntheticRecording:
    cfg = cfg or SynthConfig()
    if cfg.version not in VERSION_CONFIGS:
        raise ValueError(f"unknown generator version {cfg.version} ({', '.join(map(str, VERSION_CONFIGS))})")
    rng = np.random.default_rng(seed)
    dt = 1.0 / cfg.rate_hz
    body = walker_motion(cfg.duration_s, cfg.rate_hz, cfg.motion, rng, cfg.version)
    q_walker_device, offset, schedule = placement_schedule(
        body.step_phase, body.walking, cfg.rate_hz, rng, segment_s=cfg.placement_segment_s,
        placements=cfg.placements, version=cfg.version, bounce=body.bounce_z, walker=body.walker,
        trunk_sway=body.trunk_sway)
    device = _with_offset(body, offset, dt) if cfg.version >= 2 else None
    q_world_device = quat_mul(quat_from_yaw(body.heading), q_walker_device)
    gyro_true = ideal_gyro(q_world_device, dt)
    acc_true = ideal_acc(q_world_device, (device or body).a_world)
    gyro_m, acc_m, errors = corrupt(gyro_true, acc_true, dt, cfg.noise, rng)
    if cfg.version >= 2:
        shake_gyro, shake_acc = walking_vibration(body.walking * shake_gain(schedule, body.t), dt, cfg.noise, rng,
                                                  hand_transmission(schedule, body.t, body.walker),
                                                  hand_rotation(schedule, body.t, body.walker))
        gyro_m, acc_m = gyro_m + shake_gyro, acc_m + shake_acc
    q_game = game_rotation_vector(q_world_device, dt, cfg.noise, rng)
    return SyntheticRecording(name or f"synth_{seed:05d}", body, q_world_device, gyro_true, acc_true,
                              gyro_m, acc_m, q_game, errors, schedule, device)


def write_recording_ronin(rec: SyntheticRecording, folder: Path, cfg: NoiseConfig, seed: int,
                          version: int = GENERATOR_VERSION) -> Path:
    """Write one recording in the RoNIN layout, with a slightly wrong calibration in info.json."""
    rng = np.random.default_rng(seed + 7_919)
    miss = cfg.calib_error_frac
    gyro_bias_est = rec.errors.gyro_bias0 * (1 + rng.normal(0, miss, 3))
    acc_bias_est = rec.errors.acc_bias0 * (1 + rng.normal(0, miss, 3))
    grav_device = quat_rotate(quat_conj(rec.q_world_device), np.array([0.0, 0.0, GRAVITY_M_S2]))
    magnet = quat_rotate(quat_conj(rec.q_world_device), np.array([0.0, 22.0, -40.0]))  # uT, mid-latitude
    info = {
        "device": "synthetic-phone",
        "imu_init_gyro_bias": gyro_bias_est.tolist(),
        "imu_acce_bias": acc_bias_est.tolist(),
        "imu_acce_scale": rec.errors.acc_scale.tolist(),
        "start_calibration": [1.0, 0.0, 0.0, 0.0],
        "start_frame": 0,
        "synthetic": {"seed": seed, "generator_version": version, "rate_hz": round(1.0 / float(np.median(np.diff(rec.t))), 6),
                      "placements": rec.schedule, "segments": rec.body.segments},
    }
    extra = {
        "synced/gyro": rec.gyro_meas - gyro_bias_est,
        "synced/linacce": rec.acc_meas - grav_device,
        "synced/grav": grav_device,
        "synced/magnet": magnet,
        "synced/rv": rec.q_world_device,
        "pose/ekf_ori": rec.q_world_device,
    }
    return write_ronin(folder, t=rec.t, gyro_uncalib=rec.gyro_meas, acce=rec.acc_meas, game_rv=rec.q_game,
                       tango_pos=rec.body.p_world, tango_ori=rec.q_world_device, info=info, extra=extra)


def manifest(n_sequences: int, seed: int, cfg: SynthConfig, unseen: tuple[int, SynthConfig] | None = None) -> dict:
    """What ``synthetic.json`` records: enough to tell whether a cached dataset is the one asked for."""
    m = {"format": "ronin", "generator": "ckanio.synthetic", "generator_version": cfg.version,
         "n_sequences": n_sequences, "seed": seed, "config": json.loads(json.dumps(cfg.to_dict()))}
    if unseen is not None:
        m["unseen"] = {"n_sequences": unseen[0], "config": json.loads(json.dumps(unseen[1].to_dict()))}
    return m


def check_target(root: Path, n_sequences: int, seed: int, cfg: SynthConfig,
                 unseen: tuple[int, SynthConfig] | None = None) -> bool:
    """Pure check before generating into ``root``: True when the identical dataset is already there
    (nothing to do), False when ``root`` is absent or empty (generate). Anything else raises one
    error and nothing is written: a manifest with other settings names the differing fields; a
    folder without our manifest (a user's files, a real dataset) is never written into."""
    root = Path(root)
    path = root / MANIFEST
    if path.is_file():
        try:
            have = json.loads(path.read_text())
        except (OSError, ValueError) as e:
            raise OutputError(path, f"unreadable synthetic manifest ({e}); nothing was written") from None
        diff = dict_diff(have, manifest(n_sequences, seed, cfg, unseen))
        if not diff:
            return True
        shown = "; ".join(diff[:4]) + (f"; and {len(diff) - 4} more" if len(diff) > 4 else "")
        raise OutputError(path, f"holds a synthetic dataset with other settings ({shown}); nothing was written: "
                                "choose another folder")
    check_output_dir(root, "dataset")
    if root.exists() and any(p.name != MARKER for p in root.iterdir()):
        raise OutputError(root, "is a ckanio dataset folder without synthetic.json; nothing was written")
    partial = root.with_name(root.name + ".partial")
    if partial.exists() and not is_owned(partial, "partial"):
        raise OutputError(partial, "exists and was not created by ckanio; nothing was written")
    return False


def write_dataset(root: str | Path, n_sequences: int, seed: int = 0, cfg: SynthConfig | None = None,
                  progress: Callable[[int, int], None] | None = None,
                  unseen: tuple[int, SynthConfig] | None = None) -> Path:
    """The explicit generation step: ``n_sequences`` recordings into ``root/<name>/`` (RoNIN layout).

    An identical dataset already in ``root`` is reused (nothing written); ``root`` must otherwise be
    absent or empty (see ``check_target``). Atomic: the walks are written into ``root.partial``
    (a folder marked as ours) and renamed, so the dataset appears only when every walk is written.
    ``unseen = (n, cfg_unseen)`` adds n walks ``unseen_000 ...`` drawn from other conditions and
    names them the test split in split.json (the benchmark's unseen column)."""
    cfg = cfg or SynthConfig()
    root = Path(root)
    if check_target(root, n_sequences, seed, cfg, unseen):
        return root
    tmp = root.with_name(root.name + ".partial")
    remove_owned(tmp, "partial")  # a crashed earlier attempt of ours
    claim_dir(tmp, "partial")
    for i in range(n_sequences):
        s = seed * 100_003 + i
        rec = synthesize(s, cfg, name=f"synth_{i:03d}")
        write_recording_ronin(rec, tmp / rec.name, cfg.noise, s, cfg.version)
        if progress:
            progress(i + 1, n_sequences)
    if unseen is not None:
        names = []
        for i in range(unseen[0]):
            s = seed * 100_003 + 50_000 + i
            rec = synthesize(s, unseen[1], name=f"unseen_{i:03d}")
            write_recording_ronin(rec, tmp / rec.name, unseen[1].noise, s, unseen[1].version)
            names.append(rec.name)
        (tmp / "split.json").write_text(json.dumps({"test": names}, indent=2))
    (tmp / MANIFEST).write_text(json.dumps(manifest(n_sequences, seed, cfg, unseen), indent=2))
    relabel(tmp, "partial", "dataset")
    if root.exists():  # empty but for our own marker (checked above); rmdir refuses anything else
        (root / MARKER).unlink(missing_ok=True)
        root.rmdir()
    tmp.rename(root)
    return root
