"""Browser workbench speed: 10 sequences x 7 models. Measures the time from `workbench view` to a
ready page (load every run + build one tab's session, i.e. what a connecting browser waits
for), then scrubbing: the mean and worst time of one slider move (markers, IMU window, EKSA map,
and, once per simulated second, the plots). Prints figures and writes viewer_speed.json.

    python benchmarks/viewer_speed.py [--models 7] [--sequences 10] [--minutes 2]
"""

from __future__ import annotations

import argparse
import json
import sys as _sys
import tempfile
import time
from pathlib import Path
from pathlib import Path as _Path

import numpy as np
from fake_runs import make_run

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)


def main(models: int = 7, sequences: int = 10, minutes: float = 2.0) -> dict:
    import viser

    from workbench.viewer.data import ViewerData
    from workbench.viewer.session import WorkbenchSession

    with tempfile.TemporaryDirectory() as tmp:
        runs = [Path(tmp) / f"model_{k}" for k in range(models)]
        for k, run in enumerate(runs):
            make_run(run, [minutes] * sequences, drift_seed=k)
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        t0 = time.perf_counter()
        data = ViewerData(runs)
        t_load = time.perf_counter() - t0
        session = WorkbenchSession(data, server.gui, server.scene)
        t_open = time.perf_counter() - t0
        seq = session._seq()
        times = []
        for t in np.linspace(seq.t[0], seq.t[-1], 200):
            s0 = time.perf_counter()
            session.set_time(float(t))
            times.append(time.perf_counter() - s0)
        s0 = time.perf_counter()
        session.select(data.sorted_names()[1])
        t_switch = time.perf_counter() - s0
        server.stop()
    out = {"models": models, "sequences": sequences, "minutes_each": minutes, "load_s": t_load, "open_s": t_open,
           "scrub_mean_ms": 1e3 * float(np.mean(times)), "scrub_p95_ms": 1e3 * float(np.percentile(times, 95)),
           "scrub_max_ms": 1e3 * float(np.max(times)), "switch_sequence_s": t_switch}
    print(f"{models} models x {sequences} sequences of {minutes:g} min: load {t_load:.2f} s, ready page {t_open:.2f} s; "
          f"slider move mean {out['scrub_mean_ms']:.1f} ms, p95 {out['scrub_p95_ms']:.1f} ms, "
          f"max {out['scrub_max_ms']:.1f} ms; switch sequence {t_switch:.2f} s")
    Path(__file__).with_name("viewer_speed.json").write_text(json.dumps(stamp(out), indent=2))
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", type=int, default=7)
    p.add_argument("--sequences", type=int, default=10)
    p.add_argument("--minutes", type=float, default=2.0)
    a = p.parse_args()
    main(a.models, a.sequences, a.minutes)
