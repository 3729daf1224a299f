"""Every generator version's complete configuration, frozen as literal values: a version's walks can always be made
again, whatever today's dataclass defaults are. ``SynthConfig.from_dict`` fills every missing field from the frozen
configuration of the version the dict names (version 1 where it names none: the manifests of version 1 had no
version field), never from today's defaults; tests/test_synthetic_versions.py checks that today's defaults are
version 2's frozen ones and hashes every version's manifest against stored hashes, so a change of a default that
would alter an old version's walks fails there.
"""

from __future__ import annotations

_NOISE_COMMON = {"gyro_bias_rad_s": 0.005, "gyro_bias_walk_rad_s2": 2e-05, "acc_bias_m_s2": 0.05,
                 "acc_bias_walk_m_s3": 0.0002, "acc_scale_std": 0.005, "yaw_drift_deg_min": 0.5,
                 "yaw_walk_deg_sqrt_s": 0.02, "calib_error_frac": 0.1}
_MOTION_COMMON = {"speed_min_m_s": 0.3, "speed_max_m_s": 2.0, "stop_prob": 0.12, "sharp_turn_prob": 0.2,
                  "smooth_turn_prob": 0.35, "preferred_speed_m_s": [0.65, 1.35]}

VERSION_CONFIGS: dict[int, dict] = {
    1: {"duration_s": 120.0, "rate_hz": 200.0, "placement_segment_s": [15.0, 45.0], "placements": None,
        "motion": dict(_MOTION_COMMON),  # preferred_speed_m_s is not read by version 1's gait
        "noise": {**_NOISE_COMMON, "gyro_noise_rad_s": 0.004, "acc_noise_m_s2": 0.04, "vibration_acc_m_s2": 0.0,
                  "vibration_gyro_rad_s": 0.0}},
    2: {"duration_s": 120.0, "rate_hz": 200.0, "placement_segment_s": [15.0, 45.0], "placements": None,
        "motion": dict(_MOTION_COMMON),
        "noise": {**_NOISE_COMMON, "gyro_noise_rad_s": 0.0025, "acc_noise_m_s2": 0.035, "vibration_acc_m_s2": 1.0,
                  "vibration_gyro_rad_s": 0.18}},
    3: {"duration_s": 120.0, "rate_hz": 200.0, "placement_segment_s": [15.0, 45.0], "placements": None,
        "motion": dict(_MOTION_COMMON),  # version 3's paths and walkers are turning.py's and walkers.py's
        # the gyro shake is 0.3: a phone that turns all the time shows the shake in |gyro| at first order (version 2's
        # walker went straight, which folds it), and 0.3 puts version 3's 3.5-5 Hz |gyro| power at the real walks'
        "noise": {**_NOISE_COMMON, "gyro_noise_rad_s": 0.0025, "acc_noise_m_s2": 0.035, "vibration_acc_m_s2": 1.0,
                  "vibration_gyro_rad_s": 0.3}},
}
VERSION_CONFIGS[4] = {**VERSION_CONFIGS[3], "motion": dict(_MOTION_COMMON), "noise": dict(VERSION_CONFIGS[3]["noise"])}
"""Version 4 is version 3's configuration; its hand passes on only a part of the trunk's motion (walkers.py, hand.py)."""
VERSION_CONFIGS[5] = {**VERSION_CONFIGS[4], "motion": dict(_MOTION_COMMON), "noise": dict(VERSION_CONFIGS[4]["noise"])}
"""Version 5 is version 4's configuration; its surge is in the inverted pendulum's phase (motion.py)."""
VERSION_CONFIGS[6] = {**VERSION_CONFIGS[5], "motion": dict(_MOTION_COMMON), "noise": dict(VERSION_CONFIGS[5]["noise"])}
"""Version 6 is version 5's configuration; its walkers slow in turns and keep stepping (motion.py, walkers.py)."""
VERSION_CONFIGS[7] = {**VERSION_CONFIGS[6], "motion": dict(_MOTION_COMMON), "noise": dict(VERSION_CONFIGS[6]["noise"])}
"""Version 7 is version 6's configuration; its hands pass on a wider spread of the gait (walkers.py)."""
VERSION_CONFIGS[8] = {**VERSION_CONFIGS[6], "motion": dict(_MOTION_COMMON), "noise": dict(VERSION_CONFIGS[6]["noise"])}
"""Version 8 is version 6's configuration; its hands spread wider in rotation (walkers.py)."""
VERSION_CONFIGS[9] = {**VERSION_CONFIGS[6], "motion": dict(_MOTION_COMMON), "noise": dict(VERSION_CONFIGS[6]["noise"])}
"""Version 9 is version 6's configuration; its walkers change speed by their step length more than their cadence
(walkers.py)."""


def complete(d: dict) -> dict:
    """``d`` (a SynthConfig dict, possibly partial) with every missing field from its version's frozen config."""
    version = d.get("version", 1)
    if version not in VERSION_CONFIGS:
        raise ValueError(f"unknown synthetic generator version {version!r} (known: {', '.join(map(str, VERSION_CONFIGS))})")
    base = VERSION_CONFIGS[version]
    out = {**base, **{k: v for k, v in d.items() if k not in ("motion", "noise")}, "version": version}
    out["motion"] = {**base["motion"], **d.get("motion", {})}
    out["noise"] = {**base["noise"], **d.get("noise", {})}
    return out
