"""``workbench train`` and ``workbench demo``: their options are generated from ckanio's config
dataclasses (ExperimentConfig, WindowConfig, TrainConfig, SyntheticSpec) plus what only the command
has (--out, --resume, --live ...), declared once in the dataclasses below; field docstrings become
the help. Nested settings are flat on the command line (``--epochs``, ``--window``), except the
demo's synthetic walks (``--synthetic.n-sequences``), whose ``seed`` would clash with the training seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated

import tyro

from ckanio.config.demo import (
    DEMO_HOLD,
    DEMO_ROTATIONS,
    DEMO_SYNTHETIC_VERSION,
    demo_experiment,
    with_demo_model_args,
)
from ckanio.config.experiment import ExperimentConfig
from ckanio.data.synthetic.generate import SyntheticSpec
from ckanio.utils.errors import UsageError
from workbench.cli.common import DEFAULT_SESSIONS, Preset, run_dir

Flat = tyro.conf.OmitArgPrefixes


@dataclass
class TrainArgs:
    """Train a registered model with the paper's protocol (Adam, lr 1e-4, batch 512, up to 100 epochs, best on
    validation) and evaluate it on the test split. Under torchrun the same command trains across processes."""
    experiment: Annotated[ExperimentConfig, Flat] = field(default_factory=ExperimentConfig)
    preset: Preset = "paper"
    """Start from a named set of training settings (paper, reduced, standard, demo); options given here override it."""
    out: Path | None = None
    """Run folder; None: sessions/<time>-<model>."""
    resume: bool = False
    """Continue the killed run in --out (with the run's own settings)."""
    live: bool = False
    """Stream losses, learning rate, activation curves and a validation walk's trajectory to the Rerun web viewer
    (served on 127.0.0.1, URL printed) while training."""
    connect: str | None = None
    """With --live: stream to this running Rerun viewer instead (e.g. rerun+http://127.0.0.1:9876/proxy)."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        from ckanio import run_experiment
        from ckanio.engine import distributed
        from workbench.reports.tables import format_run

        if self.resume and not self.out:
            raise UsageError("--resume needs --out RUN (the run folder to continue)")
        run = run_dir(self.out, self.experiment.model)
        if self.connect and not self.live:
            raise UsageError("--connect needs --live (it names where the live stream goes)")
        live = None
        if self.live:
            from workbench.rerun.live import LiveStream
            live = LiveStream(connect=self.connect)
        try:
            run_experiment(self.experiment, run, resume=self.resume, quiet=self.quiet, observer=live)
        finally:
            if live is not None:
                live.close()
        if not distributed.is_main():  # under torchrun rank 0 reports
            return 0
        print(format_run(run))
        print(health_lines(run))
        print(f"\nrun folder: {run}")
        return 0


def health_lines(run: Path) -> str:
    """The run's training-health verdicts (RUN/health.h5), one line each, under a heading."""
    from ckanio.explain.health import read_health, verdicts
    return "\ntraining health (RUN/health.h5):\n" + "\n".join(f"  {v}" for v in verdicts(read_health(run)))


REAL_DATA = f"oxiod:{Path(__file__).resolve().parents[2].parent / 'shared' / 'data' / 'oxiod_handheld'}"
"""The OxIOD handheld walks, where a checkout sits beside ../shared (the project's real-walk data)."""


def real_walk_lines(run: Path, data: str, walk: str, hold: float | str = DEMO_HOLD, quiet: bool = True,
                    rotations: int = DEMO_ROTATIONS) -> str:
    """The demo's model on the real phone walks of ``data`` (``walk``: one of them; "": every one), a line each:
    the path length ratio and yaw-aligned ATE of its own directions, standing still's ATE, and the same with its
    speeds along the phone's heading (``workbench infer --heading-fusion HOLD``; one model pass), the model read at
    ``rotations`` turns about gravity (1: once; ``workbench ensemble RUN --rotations K``); ``quiet=False`` says what
    it reads and shows the walks' progress (about 20 s a turn for the four OxIOD walks on 2 cores)."""
    if not data:
        return ""
    from ckanio.data.dataset import DataSpec
    from ckanio.deploy.infer import score_walks
    from ckanio.eval.heading_fusion import hold_name
    from ckanio.utils.errors import CkanioError

    spec = DataSpec.parse(data)
    if not Path(spec.path).exists():
        return f"\nreal phone walk: {spec.path} is absent, so the demo cannot try one (see docs/real-walks.md)"
    read = f"read at {rotations} turns about gravity" if rotations > 1 else "read once"
    if not quiet:
        print(f"\nreading the real phone walks of {spec.path} ({walk or 'every walk'}; the model {read})", flush=True)
    try:
        rows = score_walks(run, data, [walk] if walk else None, heading_fusion_s=hold, quiet=quiet,
                           rotations=rotations)
    except CkanioError as e:
        return f"\nreal phone walk: not tried ({e})"
    lines = [f"\nreal phone walks ({spec.path}; never trained on; the model {read}): the distance walked / the true "
             f"one and the ATE after the best yaw, of the model's own directions and of its speeds along the phone's "
             f"heading (--heading-fusion {hold_name(hold)})"]
    for r in rows:
        m, z, f = r["metrics"], r["zero_velocity"], r["heading_fusion"]
        lines.append(f"real phone walk {r['name']} ({r['duration_s']:.0f} s, {m['path_length_m']:.0f} m): "
                     f"{m['path_ratio']:.2f} x the distance, ATE {m['ate_yaw_aligned_m']:.1f} m; along the phone's "
                     f"heading {f['path_ratio']:.2f} x, {f['ate_yaw_aligned_m']:.1f} m "
                     f"(standing still: {z['ate_yaw_aligned_m']:.1f} m)")
    infer = f"--data {data} --heading-fusion {hold_name(hold)}"
    if rotations > 1:   # the same numbers as a folder the viewer opens: the run read at K turns, then inferred
        turned = f"{run}-rot{rotations}"
        lines.append(f"to look at them: workbench ensemble {run} --rotations {rotations} --out {turned} && workbench "
                     f"infer {turned} {infer} --out {turned}-{spec.kind}-fused{hold_name(hold)} && workbench view "
                     f"{turned}-{spec.kind}-fused{hold_name(hold)}   (why {rotations} turns: "
                     "docs/turns-and-mirrors.md)")
    else:
        out = f"{run}-{spec.kind}-fused{hold_name(hold)}"
        lines.append(f"to look at them: workbench infer {run} {infer} --out {out} && workbench view {out}")
    return "\n".join(lines)


@dataclass
class DemoArgs:
    """Generate (or reuse) synthetic pedestrian walks under sessions/_data/ (generator v6), train CKANIO briefly (the
    demo's method: step amplitude taken out, a speed-and-direction head, the speed-heading loss, 2-s windows;
    ckanio/config/demo.py; model arguments given add to its wrappers, ``amplitude raw head vector`` giving the
    published model), evaluate it on held-out walks, try it on the real phone walks beside the checkout (read at 2
    turns about gravity, one hold per walk), print the metrics and open the browser workbench."""
    experiment: Annotated[ExperimentConfig, Flat] = field(default_factory=demo_experiment)
    synthetic: SyntheticSpec = field(default_factory=lambda: SyntheticSpec(version=DEMO_SYNTHETIC_VERSION))
    preset: Preset = "demo"
    """Start from a named set of training settings (paper, reduced, standard, demo); options given here override it."""
    out: Path | None = None
    """Run folder; None: sessions/<time>-<model>."""
    resume: bool = False
    """Continue the run in --out."""
    quiet: bool = False
    """No progress output."""
    view: bool = True
    """Serve the browser workbench on the run at the end (--no-view: print the metrics and exit)."""
    host: str = "127.0.0.1"
    """Viewer bind address."""
    port: int = 0
    """Viewer port (0: a free port)."""
    real_data: str = REAL_DATA
    """Real phone walks to try the trained model on at the end, KIND:PATH (a line says so when they are absent;
    "" to skip)."""
    real_walk: str = ""
    """The walk of --real-data to try ("": every one)."""
    real_rotations: int = DEMO_ROTATIONS
    """Read the trained model at this many turns about gravity on the real walks (its velocity averaged over them,
    workbench ensemble --rotations; docs/turns-and-mirrors.md); 1: read it once."""

    def __call__(self) -> int:
        """The explicit generation step into a folder the project owns, then an ordinary run."""
        import time

        from ckanio import run_experiment
        from ckanio.data.dataset import DataSpec
        from ckanio.data.synthetic.generate import (
            SynthConfig,
            check_target,
            write_dataset,
        )
        from ckanio.engine.plan import check_request
        from ckanio.utils.progress import Progress
        from workbench.cli.common import serve_viser
        from workbench.reports.tables import format_run

        from ckanio.models.ensemble import check_turn_count
        check_turn_count(self.real_rotations, "--real-rotations")   # before anything is written; 1 reads it once
        cfg = with_demo_model_args(self.experiment)
        if cfg.data == ExperimentConfig.data:  # the default: a cache folder named after the walks it holds
            cfg = replace(cfg, data=f"synthetic:{DEFAULT_SESSIONS / '_data' / self.synthetic.folder_name()}")
        spec = DataSpec.parse(cfg.data)
        if spec.kind != "synthetic":
            raise UsageError(f"workbench demo trains on synthetic walks; --data {cfg.data} is not synthetic:PATH "
                             "(use workbench train for other data)")
        run = run_dir(self.out, cfg.model)
        s = self.synthetic
        from ckanio.data.synthetic.versions import VERSION_CONFIGS
        if s.version not in VERSION_CONFIGS:
            raise UsageError(f"--synthetic.version must be one of {', '.join(map(str, VERSION_CONFIGS))}, got {s.version}")
        synth = SynthConfig.of(s.version, duration_s=s.duration_s)
        check_request(cfg, run, self.resume)  # settings, model, output folder: before the walks are written
        check_target(Path(spec.path), s.n_sequences, s.seed, synth)
        t0 = time.monotonic()
        bar = Progress("generate synthetic", s.n_sequences, "seq", self.quiet)
        write_dataset(spec.path, s.n_sequences, s.seed, synth, lambda i, n: bar.update(i))
        run_experiment(cfg, run, resume=self.resume, quiet=self.quiet)
        print(format_run(run))
        print(health_lines(run))
        print(real_walk_lines(run, self.real_data, self.real_walk, quiet=self.quiet, rotations=self.real_rotations))
        print(f"\nrun folder: {run}   wall time: {time.monotonic() - t0:.0f} s")
        if self.view:
            return serve_viser([run], self.host, self.port)
        return 0
