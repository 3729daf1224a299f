"""Realism as numbers for each generator version against the four shared OxIOD handheld walks: `workbench data
realism` of the demo's world (30 walks of 120 s, seed 0) written by every generator version, beside the real walks,
into benchmarks/realism.json (every distance of ckanio/data/realism.py, per version, and the summaries).

    python benchmarks/realism.py [--versions 1 2 3] [--out F]      # about a minute on 2 cores; needs ../shared/data/oxiod_handheld
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import sys as _sys
import tempfile
from pathlib import Path
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

HERE = Path(__file__).resolve().parent
REAL = HERE.parent.parent / "shared" / "data" / "oxiod_handheld"


def main(versions: list[int], out_json: Path = HERE / "realism.json") -> dict:
    if not REAL.is_dir():
        raise SystemExit(f"no real walks at {REAL}: nothing to measure against")
    wb = [sys.executable, "-m", "workbench"]
    with tempfile.TemporaryDirectory(prefix="ckanio-realism-") as tmp:
        specs, labels = [], []
        for v in versions:
            data = Path(tmp) / f"v{v}"
            subprocess.run([*wb, "data", "synth", "--out", str(data), "--n", "30", "--duration", "120", "--seed", "0",
                            "--version", str(v), "--quiet"], check=True, cwd=HERE.parent)
            specs.append(f"synthetic:{data}")
            labels.append(f"synthetic v{v}")
        out = Path(tmp) / "report"
        subprocess.run([*wb, "data", "realism", *specs, f"oxiod:{REAL}", "--label", *labels, "OxIOD handheld",
                        "--out", str(out), "--quiet"], check=True, cwd=HERE.parent)
        summary = json.loads((out / "summary.json").read_text())
    res = {"real": str(REAL.name), "world": "30 walks of 120 s, seed 0 (the demo's)", "versions": versions,
           "distances": summary.pop("distances"), "summaries": summary}
    out_json.write_text(json.dumps(stamp(res), indent=2) + "\n")
    return res


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--versions", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--out", type=Path, default=HERE / "realism.json")
    a = p.parse_args()
    r = main(a.versions, a.out)
    for label, d in r["distances"].items():
        if label != "reference":
            print(label, {k: round(v, 3) if isinstance(v, float) else v for k, v in d.items()})
