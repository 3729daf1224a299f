"""Every benchmark in one go (about 20 minutes on 2 cores), merged into benchmarks/results.json.

    python benchmarks/run_all.py [--device cpu|cuda] [--skip-demo] [--only NAME ...] [--with NAME ...]

Runs (NAMES): attention_scaling (EKSA, compiled EKSA, softmax, exact Pearson kernel), throughput
(training, inference, latency, FLOP/s vs matmul peak, profile, window pipeline), compile_payoff
(eager vs torch.compile, training and inference, compile time, share of the matmul peak),
inference (1 h of IMU per backend, streaming latency, the speed goals), kan_layout (the cheaper Chebyshev-KAN
convolution, each step alone), shared_prefix (CKANIO's first stages once per walk against once per window),
infer_hour (1 h of IMU through `workbench infer` end to end), eksa_gap (the finite map
vs exp(rho^2)), recording_speed (1 h into a .rrd), viewer_speed (7 models x 10 walks) and the
end-to-end `workbench demo --no-view` wall time. The other benchmark scripts are studies or need a study's runs;
SEPARATE says why each is not run by default, the run prints that list, and ``--with NAME`` runs one as its own
script (its own JSON beside it; results.json records that it ran, when and how long). ``--only`` runs some of NAMES.
Every run merges into the existing results.json: entries not rerun (hand-kept dated figures included) are kept.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import sys as _sys
import tempfile
import time
from pathlib import Path
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def demo_wall_time() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "workbench.cli", "demo", "--no-view", "--quiet", "--out",
                            str(Path(tmp) / "demo"), "--data", f"synthetic:{Path(tmp) / 'data'}"],
                           capture_output=True, text=True, cwd=HERE.parent)
        wall = time.perf_counter() - t0
        summary = json.loads((Path(tmp) / "demo" / "metrics.json").read_text()) if r.returncode == 0 else {}
        real = demo_real_walks(Path(tmp) / "demo") if r.returncode == 0 else None
    print(f"workbench demo --no-view (fresh data): {wall:.0f} s", flush=True)
    return {"wall_seconds": wall, "returncode": r.returncode, "mean": summary.get("mean"),
            "baselines": summary.get("baselines"), "real_walks": real}


def demo_real_walks(run: Path) -> dict | None:
    """What the demo's real-walk lines print, per walk (the same scoring, ckanio.deploy.infer.score_walks): its own
    directions, its speeds along the phone's heading at the demo's hold, standing still's, the model read at the
    demo's turns about gravity (``walks``) and read once beside it (``walks_read_once``); None without ../shared."""
    from ckanio.config.demo import DEMO_HOLD, DEMO_ROTATIONS
    from ckanio.data.dataset import DataSpec
    from ckanio.deploy.infer import score_walks
    from workbench.cli.train import REAL_DATA
    if not Path(DataSpec.parse(REAL_DATA).path).is_dir():
        return None
    keys = ("path_ratio", "ate_yaw_aligned_m")

    def walks(rotations: int) -> dict:
        return {r["name"]: {"model": {k: r["metrics"][k] for k in keys},
                            "fused": {k: r["heading_fusion"][k] for k in keys},
                            "standing_still_ate_yaw_aligned_m": r["zero_velocity"]["ate_yaw_aligned_m"]}
                for r in score_walks(run, REAL_DATA, None, heading_fusion_s=DEMO_HOLD, rotations=rotations)}
    return {"heading_fusion": DEMO_HOLD, "rotations": DEMO_ROTATIONS, "walks": walks(DEMO_ROTATIONS),
            "walks_read_once": walks(1)}


NAMES = ("attention_scaling", "throughput", "compile_payoff", "inference", "kan_layout", "shared_prefix", "infer_hour",
         "eksa_gap",
         "recording_speed", "viewer_speed", "demo")
SEPARATE = {
    "amplitude_probe": "needs trained runs (sim_to_real's); about 1.5 min per run: what a model reads its speed from",
    "ate_scale": "needs inference folders of the real walks (workbench infer --data oxiod:...; --method NAME FOLDER...); "
                 "about 3 s a folder: what the real walks' ATE rewards (a path scaled, the speeds along the true direction)",
    "analyze_speed": "needs a matrix column of finished runs (--column); about 10 s once they exist",
    "device_heading": "a study of the data, not speed (about 20 s): the walking direction against the phone's heading",
    "design_choices": "12 minutes of training: the design-choice variants",
    "fusion_time": "needs trained runs; about 1.5 min a run: the heading fusion's time constant, chosen on unseen synthetic walks",
    "gait_phase": "a study of the data, not speed (about 30 s): the gait's forward-vertical phase, real and synthetic",
    "grip_changes": "a study of the data, not speed (about 30 s): the phone's tilt in one grip and at a change",
    "health_cost": "about 5 minutes: the training-health record's cost",
    "heading_probe": "about 8 minutes of training on two synthetic worlds: where the real walks' distance goes",
    "int8_accuracy": "needs trained runs (a study's) to score through int8",
    "interval_coverage": "about 10 minutes of planted studies (statistics, not speed)",
    "kan_inspect_speed": "needs the demo run (sessions/)",
    "learning_curves": "13 minutes of training: how long to train",
    "learning_fixes": "about 2 hours: the working forms beside the faithful one (issue 29)",
    "loss_comparison": "about 15 minutes of training per seed: the losses on real walks (issue 30)",
    "realism": "needs ../shared/data/oxiod_handheld; a minute: the generator versions against real walks",
    "rotations": "needs trained runs of one method (--runs RUN..., --rotations K..., --pdr FOLDER); about 2 min a run "
                 "and K: each run read at K turns about gravity on the real walks, against itself and PDR",
    "seed_ensemble": "needs trained runs of one method (sim_to_real's seeds; --members RUN..., --size, --pdr FOLDER); "
                     "about 3 min an ensemble: a seed ensemble on the real walks against one model and PDR",
    "sim_to_real": "about 2 hours: models trained on synthetic walks scored on real phone walks",
    "speed_cues": "needs ../shared/data/oxiod_handheld; a minute: where the real walks' cadence and amplitude lie",
    "turn_slowing": "needs runs trained on a v6+ world; about 20 s a run: can a model read a walker's turn slowing",
    "within_walk_cues": "needs ../shared/data/oxiod_handheld; about 30 s: what a walker's speed follows within a walk "
                        "(the step's amplitude or the cadence), real and synthetic",
    "window_choice": "needs sim_to_real's runs at several --windows; about 15 s a run: a method's window, chosen "
                     "on unseen synthetic walks",
    "study_converged": "about 3 hours: the study to convergence",
    "frame_study": "about 40 min per column on 2 cores, after the study to convergence (its cells are the baseline)",
    "frame_study_round2": "about 1.5 h on 2 cores: the frame on synth-unseen and the plain models without yaw augmentation",
}
"""Benchmark scripts run_all.py does not run by default, and why (``--with NAME`` runs one). Every script in
benchmarks/ is in NAMES or here (tests/test_speed.py)."""
HELPERS = ("machine", "fake_runs", "run_all", "sim_to_real_methods", "sim_to_real_report")
"""Modules in benchmarks/ that are not benchmarks."""


def run_separate(name: str, device: str) -> dict:
    """A separate benchmark as its own script (it writes its own JSON); what results.json keeps of it."""
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, str(HERE / f"{name}.py")], cwd=HERE.parent)
    return {"ran": time.strftime("%Y-%m-%d %H:%M"), "seconds": time.perf_counter() - t0, "returncode": r.returncode,
            "json": f"benchmarks/{name}.json"}


def run_one(name: str, device: str):
    import attention_scaling
    import compile_payoff
    import eksa_gap
    import infer_hour
    import inference
    import kan_layout
    import recording_speed
    import shared_prefix
    import throughput
    import viewer_speed

    if name == "attention_scaling":
        return attention_scaling.main(device)
    if name == "throughput":
        return throughput.main(device)
    if name == "compile_payoff":
        return compile_payoff.main(["ckanio", "ronin-resnet"], 12, HERE / "compile_payoff.json")
    if name == "inference":
        return inference.main(["ckanio", "ronin-resnet"], 72_000, HERE / "inference.json")
    if name == "kan_layout":
        return kan_layout.main([])
    if name == "shared_prefix":
        return shared_prefix.main([])
    if name == "infer_hour":
        return infer_hour.main([])
    if name == "eksa_gap":
        demo_runs = sorted((HERE.parent / "sessions").glob("*/checkpoint.pt"))
        return eksa_gap.main(demo_runs[-1].parent if demo_runs else None)
    if name == "recording_speed":
        return recording_speed.main()
    if name == "viewer_speed":
        return viewer_speed.main()
    return demo_wall_time()


def main(device: str = "cpu", skip_demo: bool = False, only: list[str] | None = None,
         extra: list[str] | None = None, path: Path = HERE / "results.json") -> dict:
    import torch

    t0 = time.perf_counter()
    results = json.loads(path.read_text()) if path.is_file() else {}  # merged into: nothing not rerun is dropped
    results["machine"] = {"platform": platform.platform(), "cpus": os.cpu_count(), "device": device,
                          "torch": torch.__version__, "python": platform.python_version()}
    names = [n for n in (only or NAMES) if not (n == "demo" and skip_demo)]
    skipped = {n: why for n, why in SEPARATE.items() if n not in (extra or [])}
    for name, why in skipped.items():
        print(f"not run: {name} ({why}; --with {name} runs it)", flush=True)
    for name in names:
        results[name] = run_one(name, device)
    for name in extra or []:
        results.setdefault("separate", {})[name] = run_separate(name, device)
    key = "total_seconds" if not only and not skip_demo else "last_partial_seconds"
    results[key] = time.perf_counter() - t0
    results["last_run"] = {"ran": names + list(extra or []), "not_run": sorted(set(NAMES) - set(names)) + sorted(skipped)}
    atomic = path.with_name(path.name + ".tmp")
    atomic.write_text(json.dumps(stamp(results), indent=2, default=str) + "\n")
    atomic.replace(path)
    print(f"benchmarks: {results[key]:.0f} s -> {path}")
    return results


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--skip-demo", action="store_true")
    p.add_argument("--only", nargs="+", choices=NAMES, help="run only these of the default set")
    p.add_argument("--with", dest="extra", nargs="+", choices=sorted(SEPARATE), default=[],
                   help="also run these separate benchmarks (studies; see SEPARATE)")
    a = p.parse_args()
    main(a.device, a.skip_demo, a.only, a.extra)
