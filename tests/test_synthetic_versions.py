"""Generator versions that can be made again (ckanio/data/synthetic/versions.py): every missing field of a config
comes from its version's frozen configuration, and every benchmark's manifest hashes to its stored value."""

from __future__ import annotations

import hashlib
import json

import pytest

from ckanio.data.synthetic.generate import GENERATOR_VERSION, SynthConfig, manifest
from ckanio.data.synthetic.versions import VERSION_CONFIGS, complete
from ckanio.study.matrix import BENCHMARKS

STORED = {  # sha256 (first 16 hex digits) of json.dumps(manifest, sort_keys=True), 2026-12-17
    ("v1", "synth-mixed"): "70742602978d0ef1", ("v1", "synth-handheld"): "0a391d3638d4f179",
    ("v1", "synth-noisy"): "d774023df984a481", ("v2", "synth-mixed"): "b3a09fc66040855b",
    ("v2", "synth-unseen"): "8934735ea08ddb3a", ("v3", "synth-mixed"): "f26c11d8dc8c5f66",
    ("v3", "synth-unseen"): "d705215b8fc7a6af"}


def test_todays_defaults_are_the_default_versions_frozen_configuration():
    assert GENERATOR_VERSION in VERSION_CONFIGS
    assert SynthConfig() == SynthConfig.from_dict({"version": GENERATOR_VERSION})
    assert json.loads(json.dumps(SynthConfig().to_dict())) == complete({"version": GENERATOR_VERSION})


def test_a_version_1_dict_gets_version_1s_noise_not_todays():
    cfg = SynthConfig.from_dict({"duration_s": 60.0, "motion": {"speed_max_m_s": 1.6}})  # a v1 manifest's config
    assert cfg.version == 1 and cfg.noise.gyro_noise_rad_s == 0.004 and cfg.noise.acc_noise_m_s2 == 0.04
    assert cfg.noise.vibration_acc_m_s2 == 0.0 and cfg.noise.vibration_gyro_rad_s == 0.0
    assert cfg.motion.speed_max_m_s == 1.6 and cfg == SynthConfig.v1(duration_s=60.0, motion=cfg.motion)
    with pytest.raises(ValueError, match="unknown synthetic generator version 99"):
        SynthConfig.from_dict({"version": 99})


@pytest.mark.parametrize("bench, column", sorted(STORED))
def test_every_benchmarks_manifest_hashes_to_its_stored_value(bench, column):
    d = next(d for d in BENCHMARKS[bench] if d.name == column)
    m = manifest(d.n_sequences, d.seed, d.synth_config(), d.unseen_part())
    assert m["generator_version"] == (2 if bench == "v3" else 1)
    if bench != "v3":
        assert m["config"]["noise"]["gyro_noise_rad_s"] in (0.004, d.config.get("noise", {}).get("gyro_noise_rad_s"))
    assert hashlib.sha256(json.dumps(m, sort_keys=True).encode()).hexdigest()[:16] == STORED[(bench, column)]
