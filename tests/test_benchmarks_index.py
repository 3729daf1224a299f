"""benchmarks/run_all.py accounts for every benchmark script (run by default, or listed as separate with a reason)
and merges into results.json without dropping what it did not rerun."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _run_all():
    sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location("run_all", BENCH / "run_all.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_benchmark_script_is_run_or_said_to_be_skipped():
    mod = _run_all()
    scripts = {p.stem for p in BENCH.glob("*.py")}
    listed = set(mod.NAMES) | set(mod.SEPARATE) | set(mod.HELPERS)
    assert scripts - {"demo"} <= listed, f"benchmarks run_all.py does not account for: {sorted(scripts - listed)}"
    assert not (set(mod.SEPARATE) & set(mod.NAMES)) and all(mod.SEPARATE.values())
    assert {n for n in listed if n != "demo"} <= scripts, "run_all.py lists a script that is gone"


def test_a_run_merges_and_never_drops_entries(tmp_path, monkeypatch, capsys):
    mod = _run_all()
    path = tmp_path / "results.json"
    path.write_text(json.dumps({"demo_2026_12_16": {"wall_seconds": 509.0}, "throughput": {"old": 1}}))
    monkeypatch.setattr(mod, "run_one", lambda name, device: {"new": name})
    monkeypatch.setattr(mod, "stamp", lambda d: d)
    out = mod.main(only=["throughput"], path=path)
    kept = json.loads(path.read_text())
    assert kept["demo_2026_12_16"] == {"wall_seconds": 509.0} and kept["throughput"] == {"new": "throughput"}
    assert out["last_run"]["ran"] == ["throughput"] and "study_converged" in out["last_run"]["not_run"]
    assert "not run: study_converged (" in capsys.readouterr().out
    mod.main(path=path, skip_demo=True)                           # a full run keeps the hand-kept entries too
    kept = json.loads(path.read_text())
    assert kept["demo_2026_12_16"] == {"wall_seconds": 509.0} and "demo" not in kept
